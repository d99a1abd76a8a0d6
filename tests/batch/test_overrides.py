"""The override hooks sweeps use: load_plan(overrides=, skill_params=), load_scene(overrides=)."""
from __future__ import annotations

import pytest

from explore.config import set_path
from explore.errors import ConfigError
from planner import load_plan
from sim.scene import load_scene
from skills.library import SkillLibrary


@pytest.fixture(scope="module")
def library():
    return SkillLibrary.default()


def test_set_path_creates_keys_indexes_lists_and_refuses_scalars():
    data = {"a": [{"b": 1}], "c": 2}
    set_path(data, "a.0.b", [1, 2])
    set_path(data, "d.e", 3)
    assert data == {"a": [{"b": [1, 2]}], "c": 2, "d": {"e": 3}}
    with pytest.raises(ConfigError, match="needs a list index 0..0"):
        set_path(data, "a.1.b", 0)
    with pytest.raises(ConfigError, match="holds int"):
        set_path(data, "c.x", 0)


def test_plan_overrides_and_skill_params_are_applied_and_checked(library):
    base = load_plan("default", library)
    plan = load_plan("default", library,
                     overrides={"limits.max_sim_time_s": 5, "sensors.tactile": "array16x16"},
                     skill_params={"find_edge": {"force_n": 2.5, "region_center.0": 0.6},
                                   "discrete_edge_track": {"step_m": 0.01}})
    assert plan.limits.max_sim_time_s == 5 and plan.sensors.tactile == "array16x16"
    find = next(n for n in plan.skill_nodes() if n.skill == "find_edge")
    assert find.params["force_n"] == 2.5
    assert find.params["region_center"] == [0.6, 0.08, 0.27]   # y and z untouched
    assert find.params["region_size"] == [0.9, 0.9, 0.75]
    track = next(n for n in plan.skill_nodes() if n.skill == "discrete_edge_track")
    assert track.params["step_m"] == 0.01
    # the plan loaded without overrides is unchanged (nothing is shared or cached)
    assert next(n for n in load_plan("default", library).skill_nodes()).params == \
        next(n for n in base.skill_nodes()).params
    with pytest.raises(ConfigError, match="did you mean 'find_edge'"):
        load_plan("default", library, skill_params={"find_egde": {"force_n": 1.0}})
    with pytest.raises(ConfigError, match="did you mean 'force_n'"):
        load_plan("default", library, skill_params={"find_edge": {"force_nn": 1.0}})
    with pytest.raises(ConfigError, match="greater than 0"):
        load_plan("default", library, overrides={"limits.max_sim_time_s": -1})
    with pytest.raises(ConfigError, match="only the plan's header"):
        load_plan("default", library, overrides={"tree.sequence": {}})


def test_scene_overrides_by_index_name_or_model():
    scene = load_scene("box_edge_tilted", {"objects.box_edge.pose.xyz": [0.5, 0.1, 0.3],
                                           "objects.0.friction": 0.3})
    assert scene.objects[0].pose.xyz == (0.5, 0.1, 0.3)
    assert scene.objects[0].object_model().friction == 0.3
    assert load_scene("box_edge_tilted").objects[0].pose.xyz == (0.55, 0.10, 0.25)
    with pytest.raises(ConfigError, match="no object 'boxx'.*did you mean 'box_edge'|no object 'boxx'.*box_edge"):
        load_scene("box_edge_tilted", {"objects.boxx.pose.xyz": [1, 2, 3]})
    with pytest.raises(ConfigError, match="at least 3"):
        load_scene("box_edge_tilted", {"objects.0.pose.xyz": [1, 2]})
