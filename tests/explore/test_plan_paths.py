"""A plan's files resolve next to the plan file; ``--robot`` swaps the arm; ``explore validate``
reports every problem of a plan with its line."""
from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from explore.app.cli import main

ROOT = Path(__file__).resolve().parents[2]

PLAN = """\
kind: plan
name: relative_files
robot: arms/my_arm.yaml
scene: scenes/my_scene.yaml
sensors: {tactile: pads/my_pad.yaml}
seed: 0
limits: {max_sim_time_s: 20, force_limit_n: 20}
tree:
  skill: approach
  params: {start_pose: {xyz: [0.55, 0.0, 0.29], rpy_deg: [180, 0, 90]}, direction: [0, 0, -1]}
"""


def _plan_folder(folder: Path) -> Path:
    """A plan with its own robot, scene and tactile files in sub-folders next to it."""
    for sub, src, name in (("arms", "sim/robots/iiwa.yaml", "my_arm.yaml"),
                           ("scenes", "sim/scenes/default.yaml", "my_scene.yaml"),
                           ("pads", "sim/sensors/wts0614.yaml", "my_pad.yaml")):
        (folder / sub).mkdir(parents=True, exist_ok=True)
        shutil.copy(ROOT / src, folder / sub / name)
    plan = folder / "plan.yaml"
    plan.write_text(PLAN)
    return plan


def _run(args: list[str]) -> tuple[int, dict]:
    out = Path(args[args.index("--out") + 1])
    code = main(["run", *args, "--no-record", "-q", "--max-sim-time", "0.3"])
    return code, json.loads((out / "result.json").read_text())


def test_a_plan_finds_its_files_from_any_working_directory(tmp_path: Path, monkeypatch) -> None:
    plan = _plan_folder(tmp_path / "project")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # neither arms/ nor scenes/ here
    code, result = _run([str(plan), "--out", str(tmp_path / "out")])
    assert result["status"] == "timeout", result["reason"]  # ran to the sim-time cap
    files = [Path(p).name for p in result["file_versions"]]
    assert {"plan.yaml", "my_arm.yaml", "my_scene.yaml"} <= set(files)
    assert "iiwa.yaml" not in files and "default.yaml" not in files


def test_a_path_next_to_the_plan_wins_over_the_working_directory(tmp_path: Path, monkeypatch) -> None:
    from explore.app.run import resolve_plan_files
    from planner import load_plan

    plan = _plan_folder(tmp_path / "project")
    decoy = tmp_path / "cwd"
    (decoy / "scenes").mkdir(parents=True)
    shutil.copy(ROOT / "sim/scenes/bent_bar.yaml", decoy / "scenes" / "my_scene.yaml")
    monkeypatch.chdir(decoy)
    paths = resolve_plan_files(load_plan(plan))
    assert paths is not None and paths.scene == (tmp_path / "project/scenes/my_scene.yaml").resolve()
    assert paths.tactile == (tmp_path / "project/pads/my_pad.yaml").resolve()


def test_behaviour_files_resolve_next_to_the_plan(tmp_path: Path, monkeypatch) -> None:
    from planner import load_plan
    from planner.plan import BehaviourNode

    (tmp_path / "objs").mkdir()
    shutil.copy(ROOT / "sim/objects/rec_notch.yaml", tmp_path / "objs" / "notch.yaml")
    (tmp_path / "data" / "mine").mkdir(parents=True)
    plan = tmp_path / "p.yaml"
    plan.write_text("""\
kind: plan
scene: default
tree:
  sequence:
    memory: true
    children:
      - behaviour: recognize
        params: {models: [objs/notch.yaml, rec_lying]}
      - behaviour: bow_recognize
        params: {dataset: data/mine}
""")
    monkeypatch.chdir(ROOT)
    nodes = [n for n in load_plan(plan).walk() if isinstance(n, BehaviourNode)]
    assert nodes[0].params.models == [str((tmp_path / "objs/notch.yaml").resolve()), "rec_lying"]
    assert nodes[1].params.dataset == str((tmp_path / "data/mine").resolve())


def test_robot_option_swaps_the_arm(tmp_path: Path) -> None:
    code, result = _run(["default", "--robot", "panda", "--out", str(tmp_path / "a")])
    files = [Path(p).name for p in result["file_versions"]]
    assert "panda.yaml" in files and "iiwa.yaml" not in files
    assert result["extra"]["robot"] == "panda"


def test_robot_option_takes_a_file_relative_to_the_working_directory(tmp_path: Path, monkeypatch) -> None:
    shutil.copy(ROOT / "sim/robots/panda.yaml", tmp_path / "my_panda.yaml")
    monkeypatch.chdir(tmp_path)
    code, result = _run(["default", "--robot", "my_panda.yaml", "--out", str(tmp_path / "b")])
    assert any(Path(p).name == "my_panda.yaml" for p in result["file_versions"])
    assert Path(result["extra"]["robot"]).is_absolute()


def test_unknown_robot_option_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", "default", "--robot", "pnda", "--out", str(tmp_path / "c"), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "'--robot'" in err and "did you mean 'panda'" in err
    assert not (tmp_path / "c" / "result.json").exists()


BAD_PLAN = """\
kind: plan
name: two_bad_references
robot: arms/nosuch.yaml
scene: defualt
tree:
  sequence:
    memory: true
    children:
      - skill: aproach
      - condition: "n_contacts >= 1"
      - behaviour: recognize
        params: {models: [rec_notchh]}
"""


def test_validate_reports_every_bad_reference_with_its_line(tmp_path: Path,
                                                           capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(BAD_PLAN)
    good = ROOT / "planner/plans/default.yaml"
    assert main(["validate", str(good), str(bad)]) == 2  # one bad file of two: still 2
    out = capsys.readouterr().out
    errors = [l for l in out.splitlines() if l.startswith("error")]
    assert len(errors) == 4, out
    assert "bad.yaml:3: 'robot': robot file 'arms/nosuch.yaml' not found" in errors[0]
    assert "bad.yaml:4: 'scene': unknown scene 'defualt' (did you mean 'default'?)" in errors[1]
    assert "bad.yaml:9: 'skill': unknown skill 'aproach' (did you mean 'approach'?)" in errors[2]
    assert "bad.yaml:11: 'params.models[0]': unknown object 'rec_notchh' (did you mean 'rec_notch'?)" in errors[3]
    assert "ok      plan    " in out and "1 valid, 1 invalid (4 problems)" in out


def test_validate_reports_every_broken_node(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "nodes.yaml"
    bad.write_text("""\
kind: plan
scene: default
tree:
  sequence:
    memory: true
    children:
      - retry: {attempts: 0, child: {condition: "True"}}
      - condition: "n_contactz >= 1"
      - sequence: {children: [{condition: "True"}]}
      - selector: {memory: false, children: [{skil: approach}]}
""")
    assert main(["validate", str(bad)]) == 2
    errors = [l for l in capsys.readouterr().out.splitlines() if l.startswith("error")]
    lines = [e.split("nodes.yaml:")[1].split(":")[0] for e in errors]
    assert lines == ["7", "8", "9", "10"], errors
    assert "did you mean 'n_contacts'" in errors[1] and "'memory: true'" in errors[2]
    assert "did you mean 'skill'" in errors[3]


def test_run_of_a_plan_with_several_problems_names_the_first_in_one_line(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(BAD_PLAN.replace('condition: "n_contacts >= 1"', "skill: palpat"))
    assert main(["run", str(bad), "--out", str(tmp_path / "o"), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "bad.yaml:9: 'skill': unknown skill 'aproach'" in err
    assert not (tmp_path / "o" / "result.json").exists()
    from explore.config import ConfigErrors
    from planner import load_plan
    from skills.library import SkillLibrary

    with pytest.raises(ConfigErrors) as info:
        load_plan(bad, SkillLibrary.default())
    assert [e.location.line for e in info.value.problems] == [9, 10]
    assert "did you mean 'palpate'" in str(info.value.problems[1])
