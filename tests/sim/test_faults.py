"""Fault injection (sim.faults): each fault changes the read-outs as declared, from the
run's generator; --fault and the sensor file's faults: section are validated."""
from __future__ import annotations

import textwrap

import numpy as np
import pytest

from explore.cli import main
from explore.errors import ConfigError
from explore.specs import FaultSpec, load_sensor_file
from explore.types import TactileFrame, Wrench
from sim.arm import load_robot_file
from sim.faults import FaultInjector, faults_from_sensor_refs, parse_fault_args

RF = load_robot_file("iiwa")[0]
TS, FT = RF.tactile_spec(), RF.ft_spec()


def injector(**kw) -> FaultInjector:
    return FaultInjector(FaultSpec(**kw), np.random.default_rng(0), TS, FT)


def frame(t: float = 0.0, value: int = 5) -> TactileFrame:
    return TactileFrame(np.full((TS.rows, TS.cols), value, dtype=np.int32), t, TS, 0)


def wrench(t: float = 1.0, fz: float = -10.0) -> Wrench:
    return Wrench(np.array([0.5, 0.0, fz]), np.array([0.3, 0.0, 0.0]), t)


def test_tactile_faults() -> None:
    inj = injector(stuck_taxels=3, dead_taxels=4)
    out = inj.frame(frame()).counts.reshape(-1)
    assert np.all(out[inj.dead_index] == 0) and np.array_equal(out[inj.stuck_index], inj.stuck_value)
    assert np.all(inj.stuck_value > TS.threshold_counts) and len(set(inj.dead_index) & set(inj.stuck_index)) == 0
    assert np.sum(out == 5) == TS.rows * TS.cols - 7
    inj = injector(tactile_nan=1.0)
    assert np.all(np.isnan(inj.frame(frame()).counts))
    inj = injector(tactile_dropout=0.5)
    lost = sum(inj.frame(frame(i * 0.004)) is None for i in range(400))
    assert 150 < lost < 250 and inj.counts["frames_dropped"] == lost


def test_ft_faults() -> None:
    w = injector(ft_saturation_n=6.0).wrench(wrench())
    assert w.force[2] == -6.0 and w.force[0] == 0.5
    assert abs(w.torque[0]) == pytest.approx(4.0 * 6.0 / 150.0)
    inj = injector(ft_bias_drift_n_per_s=2.0)
    d = inj.wrench(wrench(t=3.0)).force - wrench().force
    assert np.linalg.norm(d) == pytest.approx(6.0) and np.allclose(d / 6.0, inj.drift_dir)
    assert np.all(np.isnan(injector(ft_nan=1.0).wrench(wrench()).force))
    late = injector(ft_nan=1.0, onset_s=5.0).wrench(wrench(t=1.0))
    assert np.all(np.isfinite(late.force))  # before the onset the sensor is fine


def test_same_seed_same_faults() -> None:
    a = FaultInjector(FaultSpec(stuck_taxels=5, tactile_dropout=0.3), np.random.default_rng(11), TS, FT)
    b = FaultInjector(FaultSpec(stuck_taxels=5, tactile_dropout=0.3), np.random.default_rng(11), TS, FT)
    assert np.array_equal(a.stuck_index, b.stuck_index)
    assert [a.frame(frame(i)) is None for i in range(50)] == [b.frame(frame(i)) is None for i in range(50)]


def test_fault_args() -> None:
    f = parse_fault_args(["tactile_dropout=0.3", "ft_saturation_n=12"])
    assert f.tactile_dropout == 0.3 and f.ft_saturation_n == 12.0
    assert f.active == ["tactile_dropout", "ft_saturation_n"]
    for bad, match in (("tactil_dropout=0.3", "did you mean 'tactile_dropout'"),
                       ("tactile_dropout=2", "less than 1"), ("stuck_taxels=x", "stuck_taxels=x"),
                       ("latency_s", "expected NAME=VALUE")):
        with pytest.raises(ConfigError, match=match) as e:
            parse_fault_args([bad])
        assert "\n" not in str(e.value)


def test_cli_fault_errors_are_one_line(capsys) -> None:
    assert main(["run", "default", "--fault", "ft_nan=-1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("explore: error: --fault ft_nan=-1") and "\n" not in err


def test_sensor_file_faults_section(tmp_path) -> None:
    p = tmp_path / "faulty.yaml"
    p.write_text(textwrap.dedent("""\
        kind: sensor
        tactile: {name: faulty, rows: 6, cols: 14}
        faults:
          dead_taxels: 3
          latency_s: 0.01
    """))
    assert load_sensor_file(p).faults.dead_taxels == 3
    f = faults_from_sensor_refs([p, "ftc50_40"])
    assert f.active == ["dead_taxels", "latency_s"]
    p.write_text("kind: sensor\ntactile: {rows: 6}\nfaults:\n  dead_taxel: 3\n")
    with pytest.raises(ConfigError, match=r"faulty.yaml:4.*dead_taxel.*did you mean 'dead_taxels'"):
        load_sensor_file(p)
