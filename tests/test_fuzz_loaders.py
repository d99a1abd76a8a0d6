"""Mutated versions of every shipped YAML file through its loader (bench/fuzz/).

An outcome is fine when the file loads or the loader raises an ExploreError whose one-line
message names ``file:line``; ``explore bench fuzz`` runs the same check on ≥ 2,000 inputs.
"""
from __future__ import annotations

import re
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, Phase, given, settings

from bench.fuzz import Mutant, check, load_any, mutants, run_fuzz
from explore.app.cli import main, shipped_files
from explore.config import load_yaml, load_yaml_text
from explore.errors import ConfigError

FILES = shipped_files()


@pytest.fixture(scope="module")
def work(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


@pytest.mark.parametrize("source", FILES, ids=[f"{p.parent.name}/{p.name}" for p in FILES])
def test_mutants_load_or_fail_with_a_location(source: Path, work: Path) -> None:
    @settings(max_examples=10, database=None, deadline=None, derandomize=True,
              phases=(Phase.generate, Phase.shrink), suppress_health_check=list(HealthCheck))
    @given(mutants(source))
    def one(m: Mutant) -> None:
        out = check(m, work)
        assert out.status in ("loaded", "located_error"), (m.ops, out.message)

    one()


def test_the_shipped_files_themselves_load(work: Path) -> None:
    for source in FILES:
        out = check(Mutant(source, source.read_bytes(), ()), work)
        assert out.status == "loaded", (source, out.message)


def test_run_fuzz_counts_every_input() -> None:
    report = run_fuzz(3, FILES[:4], seed=1)
    assert report.inputs_tried == 12
    assert report.loaded + report.located_errors + report.uncaught_exceptions \
        + report.errors_without_location == 12
    assert report.uncaught_exceptions == 0 and report.errors_without_location == 0


def test_the_checker_counts_a_loader_that_breaks(work: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The oracle itself: a loader raising KeyError is 'uncaught', an ExploreError without a
    line 'unlocated'."""
    source = FILES[0]
    m = Mutant(source, source.read_bytes(), ())
    import bench.fuzz.loaders as fuzz  # check() looks load_any up there

    monkeypatch.setattr(fuzz, "load_any", lambda p: {}["x"])
    assert check(m, work).status == "uncaught"

    def unlocated(p: Path) -> None:
        raise ConfigError("something is wrong")

    monkeypatch.setattr(fuzz, "load_any", unlocated)
    assert check(m, work).status == "unlocated_error"


# ----------------------------------------------------------- what the fuzzer found (fixed)
def test_non_utf8_bytes_are_located(tmp_path: Path) -> None:
    f = tmp_path / "s.yaml"
    f.write_bytes(b"kind: sensor\nname: x\ndescription: caf\xe9\n")
    with pytest.raises(ConfigError, match=r"s\.yaml:3: not UTF-8 text \(byte 0xe9\)"):
        load_yaml(f)


def test_control_characters_are_located() -> None:
    with pytest.raises(ConfigError, match=r"f\.yaml:2: control character U\+0000"):
        load_yaml_text("a: 1\nb: x\x00\n", "f.yaml")


def test_recursive_alias_is_an_error_not_a_recursion() -> None:
    with pytest.raises(ConfigError, match=r"f\.yaml:1: 'loop\[0\]': .*recursive alias"):
        load_yaml_text("loop: &r [*r]\n", "f.yaml")


def test_alias_bomb_stops_early() -> None:
    text = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
        f"{chr(98 + k)}: &{chr(98 + k)} [{', '.join(['*' + chr(97 + k)] * 9)}]\n" for k in range(8))
    t0 = time.perf_counter()
    with pytest.raises(ConfigError, match="expands to more than"):
        load_yaml_text(text, "f.yaml")
    assert time.perf_counter() - t0 < 30  # 9**9 values would never finish


def test_deep_nesting_and_huge_integers_are_located() -> None:
    with pytest.raises(ConfigError, match=r"f\.yaml:1: .*nested deeper than"):
        load_yaml_text("a: " + "[" * 150 + "]" * 150, "f.yaml")
    with pytest.raises(ConfigError, match=r"f\.yaml:1: .*nested too deeply"):
        load_yaml_text("a: " + "[" * 3000 + "]" * 3000, "f.yaml")
    with pytest.raises(ConfigError, match=r"f\.yaml:2: 'b': unreadable value"):
        load_yaml_text("a: 1\nb: 1" + "0" * 5000, "f.yaml")


def test_mistagged_scalars_are_located() -> None:
    # found by `explore bench fuzz`: PyYAML raised AttributeError on this one
    with pytest.raises(ConfigError, match=r"f\.yaml:2: 'b': '0\.03' is not a valid timestamp"):
        load_yaml_text("a: 1\nb: !!timestamp 0.03\n", "f.yaml")
    for text in ("b: !!int abc\n", "b: !!float x\n", "b: !!bool maybe\n"):
        with pytest.raises(ConfigError, match=r"f\.yaml:1"):
            load_yaml_text(text, "f.yaml")


def _plan_with(tmp_path: Path, start_pose: str) -> Path:
    """A plan whose approach leaf starts from ``start_pose`` (the skill's pose parameter)."""
    p = tmp_path / "p.yaml"
    p.write_text("kind: plan\nscene: default\ntree:\n  skill: approach\n"
                 f"  params: {{start_pose: {start_pose}, direction: [0, 0, -1]}}\n")
    return p


@pytest.mark.parametrize("pose", ["{xyz: [0.5, .nan, 0.3]}", "{xyz: [0.5, 0, '']}",
                                  "{xyz: [0.5, 0, 1" + "0" * 400 + "]}",
                                  "{xyz: [0.5, 0, 0.3], rpy_deg: [.inf, 0, 0]}",
                                  "{xyz: [0.5, 0, 0.3], quat_xyzw: [0, 0, 0, 0]}"])
def test_bad_skill_pose_parameters_are_rejected(tmp_path: Path, pose: str) -> None:
    with pytest.raises(ConfigError, match=r"p\.yaml:\d+: .*start_pose"):
        load_any(_plan_with(tmp_path, pose))


def test_nan_in_a_config_model_is_rejected(tmp_path: Path) -> None:
    scene = (Path(__file__).resolve().parent.parent / "sim/scenes/default.yaml").read_text()
    p = tmp_path / "scenes" / "s.yaml"
    p.parent.mkdir()
    p.write_text(scene.replace("xy: [0.6, 0.0]", "xy: [.nan, 0.0]"))
    with pytest.raises(ConfigError, match=r"s\.yaml:\d+: 'table\.xy\[0\]': input should be a finite number"):
        load_any(p)


def test_validate_reports_a_mutant_in_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "bad.yaml"
    f.write_bytes(b"kind: robot\n\xff\xfe\n")
    assert main(["validate", str(f)]) == 2
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("error") and "bad.yaml:2:" in out[0]


def _iiwa_file_with(tmp_path: Path, old: str, new: str) -> Path:
    """``tmp_path/r.yaml``: the shipped iiwa robot file with ``old`` replaced by ``new``."""
    text = (Path(__file__).resolve().parent.parent / "sim/robots/iiwa.yaml").read_text()
    assert old in text
    p = tmp_path / "r.yaml"
    p.write_text(text.replace(old, new))
    return p


def test_robot_flange_link_must_be_in_the_urdf(tmp_path: Path) -> None:
    text = (Path(__file__).resolve().parent.parent / "sim/robots/iiwa.yaml").read_text()
    p = _iiwa_file_with(tmp_path, "flange_link: lbr_iiwa_link_7", "flange_link: lbr_iiwa_link_77")
    with pytest.raises(ConfigError, match=r"r\.yaml:\d+: 'flange_link': link 'lbr_iiwa_link_77' is not in "
                                          r"model\.urdf \(did you mean 'lbr_iiwa_link_7'\?\)"):
        load_any(p)
    p.write_text(text.replace("pybullet_data:kuka_iiwa/model.urdf", "pybullet_data:nope.urdf"))
    with pytest.raises(ConfigError, match=r"'urdf': URDF 'pybullet_data:nope\.urdf' not found"):
        load_any(p)  # the acronym keeps its capitals


def test_robot_home_posture_has_one_angle_per_joint(tmp_path: Path) -> None:
    text = (Path(__file__).resolve().parent.parent / "sim/robots/panda.yaml").read_text()
    p = tmp_path / "r.yaml"
    bad = re.sub(r"(?m)^home_q_deg: \[.*\]$", "home_q_deg: [0, -10, 0, -120, 0, 110, 45, 0, 0]", text)
    assert bad != text
    p.write_text(bad)
    # the gripper below the flange is cut off: 7 joints, not 9
    with pytest.raises(ConfigError, match=r"r\.yaml:\d+: 'home_q_deg': expected 7 angles .* got 9"):
        load_any(p)


def test_odd_values_drawn_into_a_mutant_are_copies() -> None:
    """A mutant's later mutations change its lists and mappings in place; were those the
    shared _ODD_VALUES, hypothesis' replay of a case would draw differently (it raised
    FlakyStrategyDefinition on bow_star.yaml)."""
    from hypothesis import strategies as st

    from bench.fuzz import _ODD_VALUES, _odd_value

    before = repr(_ODD_VALUES)

    @settings(max_examples=200, database=None, deadline=None, phases=(Phase.generate,))
    @given(st.data())
    def mutate(data) -> None:
        v = _odd_value(data.draw, [1.0])
        if isinstance(v, list):
            v.append("appended")
        elif isinstance(v, dict):
            v["added"] = 1

    mutate()
    assert repr(_ODD_VALUES) == before


# ------------------------------------------------------------------ the command line (bench/fuzz/)
def test_the_generated_command_lines_hold_what_issue_18_names() -> None:
    from bench.fuzz import cli_cases

    cases = set(cli_cases())
    for case in [("run", "default", "--se", "1"),                 # abbreviated
                 ("run", "default", "--seedd", "1"),              # misspelt
                 ("run", "default", "--max-sim-time", "nan"),     # bad values
                 ("run", "default", "--seed", "abc"),
                 ("run", "default", "--out", ""),                 # empty paths
                 ("batch", "approach_force", "--out", "{file}"),
                 ("plan",), ("dataset",), ("skills",),            # missing actions
                 ("plan", "show"), ("frobnicate",), ("bench", "sim", "--js")]:
        assert case in cases, case
    assert len(cases) > 400


def test_every_bad_command_line_is_one_line_and_exit_2(monkeypatch: pytest.MonkeyPatch) -> None:
    """``explore bench fuzz`` with short settings (one file, two mutants): its command-line
    part runs every generated case."""
    import bench.fuzz.benchmark
    from bench.fuzz import bench_fuzz, cli_cases

    monkeypatch.setattr(bench.fuzz.benchmark, "shipped_files", lambda: FILES[:1])  # where bench_fuzz lists them
    out = bench_fuzz(examples_per_file=2)
    assert out["inputs_tried"] == 2 and out["uncaught_exceptions"] == 0
    assert out["cli_cases"] == len(cli_cases())
    assert (out["cli_tracebacks"], out["cli_multiline_errors"], out["cli_wrong_exit"]) == (0, 0, 0), \
        out["cli_failures"]
    assert out["cli_failures"] == []


def test_the_command_line_checker_counts_what_is_wrong(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """The oracle itself: a good command line gets to its work (a wrong exit for a bad
    line); a main that raises, prints two lines or exits 0 is counted."""
    import sys

    import explore.app.cli
    from bench.fuzz import check_cli, run_cli_fuzz

    monkeypatch.chdir(tmp_path)
    assert check_cli(["run", "default", "--max-sim-time", "1"]).ran == "a simulated run"
    assert check_cli(["bench", "sim"]).ran == "benchmark sim"
    assert check_cli(["run", "default", "--seed", "-1"]).problems == []

    def two_lines(argv: list[str]) -> int:
        print("explore: error: one\nexplore: error: two", file=sys.stderr)
        return 2

    fakes = {"raises": lambda argv: {}["x"], "two_lines": two_lines, "exit_0": lambda argv: 0}
    for name, fake in fakes.items():
        monkeypatch.setattr(explore.app.cli, "main", fake)
        report = run_cli_fuzz(cases=[("x",)])
        assert report.cli_cases == 1 and len(report.cli_failures) == 1, name
        counts = (report.cli_tracebacks, report.cli_multiline_errors, report.cli_wrong_exit)
        assert counts == {"raises": (1, 0, 0), "two_lines": (0, 1, 0), "exit_0": (0, 1, 1)}[name], name


def test_a_urdf_joint_without_its_links_is_a_located_error(tmp_path: Path) -> None:
    import pybullet_data

    urdf = (Path(pybullet_data.getDataPath()) / "kuka_iiwa" / "model.urdf").read_text()
    bad = urdf.replace('<parent link="lbr_iiwa_link_3"/>', "", 1)
    assert bad != urdf
    (tmp_path / "arm.urdf").write_text(bad)
    p = _iiwa_file_with(tmp_path, "pybullet_data:kuka_iiwa/model.urdf", "arm.urdf")
    with pytest.raises(ConfigError, match=r"r\.yaml:\d+: 'urdf': the URDF arm\.urdf: joint 'lbr_iiwa_joint_4' "
                                          r"has no <parent link=\.\.\.>"):
        load_any(p)
