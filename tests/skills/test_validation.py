"""Skill files are validated before any motion: every problem names file:line and, for
names, the closest valid one."""
from __future__ import annotations

import textwrap
from pathlib import Path

import pytest

from explore.errors import ConfigError
from skills.library import LIBRARY_DIR, SkillLibrary, list_skills, show_skill, validate_skill_file
from skills.primitives import primitive_schema

GOOD = """\
kind: skill
name: poke
description: touch once
type: discrete
params:
  force_n: {type: float, unit: N, default: 4.0, min: 0.5, max: 40, description: press force}
  depth_m: {type: float, unit: m, default: 0.02}
vars: {n: 0}
outputs: [contacts]
states:
  approach:
    do:
      - guarded_move: {max_travel_m: "$depth_m * 2", stop_force_n: 1.0}
    transitions:
      - {when: "not found", goto: failure, reason: nothing there}
      - {goto: press}
  press:
    do:
      - press_to_force: {force_n: $force_n}
      - record_contact: {edge: false}
    set: {n: "n + 1"}
    transitions:
      - {goto: success}
"""


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "poke.yaml"
    p.write_text(textwrap.dedent(text))
    return p


def error_of(tmp_path: Path, old: str, new: str) -> str:
    assert old in GOOD, old
    with pytest.raises(ConfigError) as exc:
        validate_skill_file(write(tmp_path, GOOD.replace(old, new, 1)))
    return str(exc.value)


def line_of(text: str, fragment: str) -> int:
    return next(i for i, line in enumerate(text.splitlines(), 1) if fragment in line)


def test_good_file_validates(tmp_path: Path) -> None:
    skill = validate_skill_file(write(tmp_path, GOOD))
    assert skill.name == "poke" and skill.kind == "discrete"
    assert set(skill.params) >= {"force_n", "depth_m", "force_limit_n", "timeout_s"}


def test_unknown_primitive_names_line_and_suggests(tmp_path: Path) -> None:
    msg = error_of(tmp_path, "guarded_move:", "guarded_mvoe:")
    text = GOOD.replace("guarded_move:", "guarded_mvoe:")
    assert msg.startswith(f"{tmp_path.name}/poke.yaml:{line_of(text, 'guarded_mvoe')}:") or \
        f"poke.yaml:{line_of(text, 'guarded_mvoe')}:" in msg
    assert "unknown primitive 'guarded_mvoe'" in msg and "did you mean 'guarded_move'" in msg


def test_unknown_primitive_argument(tmp_path: Path) -> None:
    msg = error_of(tmp_path, "stop_force_n: 1.0", "stop_fource_n: 1.0")
    assert f"poke.yaml:{line_of(GOOD, 'stop_force_n')}:" in msg
    assert "'stop_fource_n' is not a parameter of 'guarded_move'" in msg
    assert "did you mean 'stop_force_n'" in msg


def test_literal_argument_is_type_checked(tmp_path: Path) -> None:
    msg = error_of(tmp_path, "{edge: false}", "{edge: maybe}")
    assert f"poke.yaml:{line_of(GOOD, 'record_contact')}:" in msg and "'maybe'" in msg


def test_unknown_transition_target(tmp_path: Path) -> None:
    msg = error_of(tmp_path, "goto: press}", "goto: pres}")
    assert f"poke.yaml:{line_of(GOOD, 'goto: press')}:" in msg
    assert "'pres' is not a state" in msg and "did you mean 'press'" in msg


def test_unknown_state_key(tmp_path: Path) -> None:
    msg = error_of(tmp_path, "    transitions:\n      - {goto: success}", "    transitons:\n      - {goto: success}")
    assert f"poke.yaml:{line_of(GOOD, '      - {goto: success}') - 1}:" in msg
    assert "'transitons' is not a known key" in msg and "did you mean 'transitions'" in msg


def test_unknown_parameter_in_expression(tmp_path: Path) -> None:
    msg = error_of(tmp_path, '"$depth_m * 2"', '"$dpeth_m * 2"')
    assert f"poke.yaml:{line_of(GOOD, 'depth_m * 2')}:" in msg
    assert "unknown name 'dpeth_m'" in msg and "did you mean 'depth_m'" in msg


def test_set_of_undeclared_variable(tmp_path: Path) -> None:
    msg = error_of(tmp_path, 'set: {n: "n + 1"}', 'set: {m: "n + 1"}')
    assert f"poke.yaml:{line_of(GOOD, 'set: {n')}:" in msg and "'m' is not a variable" in msg


def test_bad_default_and_param_type(tmp_path: Path) -> None:
    msg = error_of(tmp_path, "default: 4.0, min: 0.5", "default: 50.0, min: 0.5")
    assert f"poke.yaml:{line_of(GOOD, 'force_n: {type')}:" in msg and "above the maximum 40" in msg
    msg = error_of(tmp_path, "{type: float, unit: m, default: 0.02}", "{type: flaot, unit: m, default: 0.02}")
    assert "'flaot' is not a valid choice" in msg and "did you mean 'float'" in msg


def test_state_without_transitions(tmp_path: Path) -> None:
    msg = error_of(tmp_path, "    transitions:\n      - {goto: success}\n", "")
    assert "state 'press' has no transitions" in msg


def test_bind_checks_names_and_values() -> None:
    lib = SkillLibrary.default()
    with pytest.raises(ConfigError, match=r"unknown skill 'discrete_edge_trak' \(did you mean 'discrete_edge_track'\?\)"):
        lib.bind("discrete_edge_trak", {})
    with pytest.raises(ConfigError, match=r"'stepm' is not a parameter of skill 'discrete_edge_track' \(did you mean 'step_m'\?\)"):
        lib.bind("discrete_edge_track", {"stepm": 0.01})
    with pytest.raises(ConfigError, match=r"'fst' is not a valid choice \(did you mean 'fts'\?\)"):
        lib.bind("discrete_edge_track", {"sensors": "fst"})
    with pytest.raises(ConfigError, match="above force_limit_n"):
        lib.bind("approach", {"force_n": 30.0})
    from explore.errors import Location
    with pytest.raises(ConfigError) as exc:
        lib.bind("approach", {"speed": 1}, Location("plans/x.yaml", 7, 3, "leaf.params"))
    assert str(exc.value).startswith("plans/x.yaml:7: 'leaf.params':")
    bound = lib.bind("discrete_edge_track", {"sensors": "ts"})
    assert bound["step_m"] == 0.01 and bound["force_n"] == 8.0 and bound["force_limit_n"] == 20.0


def test_every_built_in_skill_validates_and_describes() -> None:
    files = sorted(LIBRARY_DIR.glob("*.yaml"))
    assert {f.stem for f in files} >= {"approach", "palpate", "discrete_edge_track", "zero_force_align",
                                       "continuous_edge_follow", "contour_follow", "probe_region"}
    lib = SkillLibrary.default()
    for f in files:
        skill = validate_skill_file(f)
        d = lib.describe(skill.name)
        assert d["params"]["force_limit_n"]["default"] == 20.0
        assert all(p["description"] for p in d["params"].values()), skill.name
    d = lib.describe("continuous_edge_follow")
    assert d["kind"] == "continuous"
    assert d["params"]["force_n"] == {"type": "float", "unit": "N", "default": 6.0, "min": 0.5, "max": 40.0,
                                      "description": d["params"]["force_n"]["description"]}
    text = show_skill("discrete_edge_track", lib)
    assert "step_m" in text and "default 0.01 m" in text
    assert "probe_region" in list_skills(lib)


def test_primitive_schema_has_types_defaults_units() -> None:
    schema = primitive_schema()
    assert {"guarded_move", "press_to_force", "zero_force_align", "record_contact", "step_along_edge"} <= set(schema)
    g = schema["guarded_move"]["params"]["max_travel_m"]
    assert g == {"type": "float", "default": 0.05, "required": False, "unit": "m",
                 "description": g["description"]}
    assert schema["guarded_move"]["kind"] == "movement"
    assert "contact" in schema["guarded_move"]["events"]


CONTINUOUS = """\
kind: skill
name: slide
description: follow an edge
type: continuous
params:
  force_n: {type: float, unit: N, default: 6.0, description: force}
controller:
  force: {setpoint_n: $force_n, tolerance_n: 1.0}
  tactile:
    - {feature: cop_y, gain: 4.0, twist: vy}
  feed: {speed_m_s: 0.01}
  phases:
    - {name: follow, feed: 1, until: [corner], next: {corner: done}}
    - name: done
      do: [{depart: {distance_m: 0.01}}]
"""


def test_continuous_controller_is_validated(tmp_path: Path) -> None:
    def err(old: str, new: str) -> str:
        p = tmp_path / "slide.yaml"
        p.write_text(CONTINUOUS.replace(old, new, 1))
        with pytest.raises(ConfigError) as exc:
            validate_skill_file(p)
        return str(exc.value)

    p = tmp_path / "ok.yaml"
    p.write_text(CONTINUOUS)
    assert validate_skill_file(p).kind == "continuous"
    msg = err("feature: cop_y", "feature: cop_z")
    assert f"slide.yaml:{line_of(CONTINUOUS, 'feature: cop_y')}:" in msg
    assert "unknown feature 'cop_z'" in msg and "did you mean 'cop_y'" in msg
    msg = err("next: {corner: done}", "next: {corner: dnoe}")
    assert "'dnoe' is not a phase" in msg and "did you mean 'done'" in msg
    msg = err("setpoint_n: $force_n", "setpoint_n: $forse_n")
    assert "unknown name 'forse_n'" in msg and "did you mean 'force_n'" in msg
    msg = err("twist: vy", "twist: vz_tool")
    assert "'vz_tool' is not a valid choice" in msg
    msg = err("until: [corner]", "until: [corners]")
    assert "'corners' is not a valid choice" in msg and "did you mean 'corner'" in msg


@pytest.mark.parametrize("line, key", [
    ("force: {setpoint_n: 5.0, tolerance_n: 1.0, max_speed_m_s: -0.01}", "controller.force.max_speed_m_s"),
    ("force: {setpoint_n: 5.0, tolerance_n: 0.0}", "controller.force.tolerance_n"),
    ("force: {setpoint_n: -5.0, tolerance_n: 1.0}", "controller.force.setpoint_n"),
])
def test_controller_numbers_with_a_sign_are_range_checked(tmp_path: Path, line: str, key: str) -> None:
    p = tmp_path / "bad_follow.yaml"
    p.write_text(textwrap.dedent(f"""\
        kind: skill
        name: bad_follow
        type: continuous
        controller:
          {line}
          feed: {{speed_m_s: 0.01}}
          phases:
            - {{name: follow, feed: 1, until: [corner]}}
        """), encoding="utf-8")
    with pytest.raises(ConfigError) as err:
        validate_skill_file(p)
    assert f"bad_follow.yaml:5: '{key}'" in str(err.value)


def test_zero_directions_are_refused_with_their_location(tmp_path: Path) -> None:
    """A zero vector is no direction: a skill parameter declared ``nonzero``, a literal
    primitive argument and a substituted one each say so instead of moving nowhere."""
    lib = SkillLibrary.default()
    with pytest.raises(ConfigError, match=r"parameter 'direction': a direction must not be the zero vector"):
        lib.bind("approach", {"direction": [0, 0, 0]})
    with pytest.raises(ConfigError, match=r"parameter 'approach': a direction must not be the zero vector"):
        lib.bind("probe_region", {"approach": [0.0, 0.0, 0.0]})
    assert lib.bind("approach", {"direction": [0, 0, -2]})["direction"] == [0.0, 0.0, -2.0]
    msg = error_of(tmp_path, "stop_force_n: 1.0}", "stop_force_n: 1.0, direction_world: [0, 0, 0]}")
    assert msg.startswith(f"{tmp_path.name}/poke.yaml:{line_of(GOOD, 'guarded_move')}:") or \
        f"poke.yaml:{line_of(GOOD, 'guarded_move')}:" in msg, msg
    assert "zero vector" in msg
    msg = error_of(tmp_path, "  depth_m: {type: float, unit: m, default: 0.02}",
                   "  depth_m: {type: float, unit: m, default: 0.02, nonzero: true}")
    assert "nonzero applies to type vec3" in msg and f"poke.yaml:{line_of(GOOD, 'depth_m: {')}" in msg, msg
