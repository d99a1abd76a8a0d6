"""``explore calibrate`` on recordings simulated with known parameters (bench/calibration.py:
the test stand, written as a ROS 2 bag by rosbags' writer), its bad inputs, and a run with the
sensor file it writes."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from bench.calibration import DEAD_TAXELS, simulate_presses, truth_spec, write_bag
from explore.app.cli import main
from explore.config import load_model
from explore.specs import SensorFile
from tests.plans import TOUCH_PLAN

#: docs/calibration.md's tolerances (measured with bench calibration)
CURVE_REL, PSF_REL, NOISE_REL, GAIN_ABS = 0.01, 0.05, 0.05, 0.01


@pytest.fixture(scope="module")
def faulty_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """3 dead taxels, +10 % gain on 8 taxels, curve 80 kPa, PSF 2 mm, noise 3 counts."""
    rec = simulate_presses(truth_spec(faulty=True), seed=0)
    return write_bag(tmp_path_factory.mktemp("bags") / "presses", rec)


def _one_line_error(capsys: pytest.CaptureFixture[str], *words: str) -> str:
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("explore: error: "), err
    for w in words:
        assert w in err, err
    return err


def test_calibrate_recovers_the_known_sensor_and_writes_a_sensor_file(
        faulty_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "my_sensor.yaml"
    assert main(["calibrate", str(faulty_bag), "--sensor", "wts0614", "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "curve_pressure_pa  60000" in printed and "3 dead, 0 stuck" in printed
    assert f"written     {out}" in printed
    text = out.read_text()
    assert text.startswith("# Calibrated by 'explore calibrate' from the recording presses")
    assert "# flat presses: 5 (" in text and "force balance rms" in text
    got = load_model(out, SensorFile).tactile
    truth = truth_spec(faulty=True)
    assert got is not None
    assert got.curve_pressure_pa == pytest.approx(truth.curve_pressure_pa, rel=CURVE_REL)
    assert got.psf_sigma_m == pytest.approx(truth.psf_sigma_m, rel=PSF_REL)
    assert got.noise_counts == pytest.approx(truth.noise_counts, rel=NOISE_REL)
    assert sorted(got.dead_taxels) == sorted(DEAD_TAXELS)
    live = ~truth.dead_mask()
    assert np.max(np.abs(got.gain_matrix() - truth.gain_matrix())[live]) < GAIN_ABS
    # the rest is the given file's
    assert got.pitch_m == truth.pitch_m and got.contact_recess_m == truth.contact_recess_m
    assert main(["validate", str(out)]) == 0
    assert "1 valid, 0 invalid" in capsys.readouterr().out


def test_a_run_uses_the_calibrated_file(faulty_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["calibrate", str(faulty_bag), "--sensor", "wts0614", "--out", "my_sensor.yaml"]) == 0
    (tmp_path / "touch.yaml").write_text(
        TOUCH_PLAN.replace("seed: 3", "seed: 3\nsensors: {tactile: my_sensor.yaml}"))
    capsys.readouterr()
    code = main(["run", "touch.yaml", "--no-record", "--no-png", "-q", "--max-sim-time", "0.5", "--out", "r"])
    assert code in (0, 1), capsys.readouterr().err
    result = yaml.safe_load((tmp_path / "r" / "result.json").read_text())
    events = result["extra"]["sensor_health"]["events"]
    assert [e["fault"] for e in events] == ["known_dead_taxels"]
    assert "taxels [17, 40, 66] dead (known from the sensor file)" == events[0]["message"]


def test_topics_are_mapped_by_a_topics_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rec = simulate_presses(truth_spec(), seed=1, flat_forces_n=(5.0, 20.0), point_forces_n=(1.0,),
                           hold_s=0.04, free_s=0.1)
    bag = write_bag(tmp_path / "other", rec, tactile_topic="/wts/frames", wrench_topic="/ft/wrench")
    out = tmp_path / "s.yaml"
    assert main(["calibrate", str(bag), "--sensor", "wts0614", "--out", str(out)]) == 2
    _one_line_error(capsys, "no topic '/explore/tactile' (tactile)", "'/ft/wrench'", "'/wts/frames'", "--topics")
    assert not out.exists()
    topics = tmp_path / "topics.yaml"
    topics.write_text("topics: {tactile: /wts/frames, wrench: /ft/wrench}\n")
    assert main(["calibrate", str(bag), "--sensor", "wts0614", "--out", str(out), "--topics", str(topics)]) == 0
    assert load_model(out, SensorFile).tactile.curve_pressure_pa == pytest.approx(80_000.0, rel=CURVE_REL)
    topics.write_text("topics: {tactle: /wts/frames}\n")
    assert main(["calibrate", str(bag), "--sensor", "wts0614", "--out", str(out), "--topics", str(topics)]) == 2
    _one_line_error(capsys, "topics.yaml:1", "did you mean 'tactile'")


def test_bad_inputs_are_one_line_errors_and_write_nothing(
        faulty_bag: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "s.yaml"
    assert main(["calibrate", str(tmp_path / "nothing"), "--sensor", "wts0614", "--out", str(out)]) == 2
    _one_line_error(capsys, "nothing: no such recording")
    assert main(["calibrate", str(faulty_bag), "--sensor", "array16x16", "--out", str(out)]) == 2
    _one_line_error(capsys, "tactile frames are 6 x 14 (height x width), sensor 'array16x16' is 16 x 16")
    assert main(["calibrate", str(faulty_bag), "--sensor", "ftc50_40", "--out", str(out)]) == 2
    _one_line_error(capsys, "the sensor file has no tactile section")
    not_a_bag = tmp_path / "x.mcap"
    not_a_bag.write_text("hello")
    assert main(["calibrate", str(not_a_bag), "--sensor", "wts0614", "--out", str(out)]) == 2
    _one_line_error(capsys, "x.mcap: not a readable ROS 2 bag or MCAP file")
    assert not out.exists()
    assert main(["calibrate", str(faulty_bag), "--sensor", "wts0614", "--out", str(not_a_bag / "s.yaml")]) == 2
    _one_line_error(capsys, "x.mcap/s.yaml: cannot write it")


def test_too_few_presses_for_a_parameter_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rec = simulate_presses(truth_spec(), seed=2, flat_forces_n=(5.0, 20.0), point_places=(), hold_s=0.04,
                           free_s=0.1)
    bag = write_bag(tmp_path / "flat_only", rec)
    out = tmp_path / "s.yaml"
    assert main(["calibrate", str(bag), "--sensor", "wts0614", "--out", str(out)]) == 2
    _one_line_error(capsys, "flat_only: 0 point-contact frames: the PSF needs at least 4")
    assert not out.exists()
