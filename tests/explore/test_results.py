"""result.json: atomic writes, JSON conversion, the RunResult round trip."""
from __future__ import annotations

import dataclasses
import enum
import json
import math
from pathlib import Path

import numpy as np
import pytest

import explore.app.results as results
from explore.app.results import RunResult, read_result_json, write_result_json
from explore.haptic.fusion import Contact, ContactKind
from explore.io import file_sha256, to_jsonable
from explore.types import Pose
from skills.base import ShapeEstimate


def contacts() -> list[Contact]:
    return [
        Contact(time_s=0.25, kind=ContactKind.TS, position_w=[0.5, 0.0, 0.1],
                normal_w=[0.0, 0.0, 1.0], force_n=3.5, position_pad_m=[0.001, -0.002],
                sigma_m=0.002, safe=True, features={"theta_rad": 0.1, "q2": np.float64(0.01)},
                tool_pose=Pose([0.5, 0.0, 0.1], [1.0, 0.0, 0.0, 0.0])),
        Contact(time_s=0.75, kind=ContactKind.FTS, position_w=[0.52, 0.01, 0.1],
                normal_w=[0.0, 1.0, 0.0], force_n=7.0, position_pad_m=[0.026, 0.0],
                sigma_m=math.nan, safe=False, features={"side": "+x", "alpha_rad": np.nan}),
    ]


def test_nan_and_numpy_become_plain_json() -> None:
    class Color(enum.Enum):
        RED = "red"

    @dataclasses.dataclass
    class D:
        a: np.ndarray
        b: float

    data = {
        "nan": math.nan, "inf": -math.inf, "np_nan": np.float32("nan"),
        "arr": np.array([[1.0, np.nan], [np.inf, 2.0]]), "ints": np.arange(3, dtype=np.int16),
        "i64": np.int64(7), "f32": np.float32(0.5), "bool": np.bool_(True),
        "enum": Color.RED, "kind": ContactKind.FTS, "path": Path("/tmp/x.yaml"),
        "dc": D(np.array([np.nan, 1.0]), math.nan), "tuple": (1, 2.0, None), 3: "int key",
        "pose": Pose([1.0, 2.0, 3.0]),
    }
    out = to_jsonable(data)
    text = json.dumps(out, allow_nan=False)  # strict JSON: no NaN tokens
    assert "NaN" not in text and "Infinity" not in text
    assert out["nan"] is None and out["inf"] is None and out["np_nan"] is None
    assert out["arr"] == [[1.0, None], [None, 2.0]]
    assert out["ints"] == [0, 1, 2] and out["i64"] == 7 and out["f32"] == 0.5 and out["bool"] is True
    assert out["enum"] == "red" and out["kind"] == "FTS" and type(out["kind"]) is str
    assert out["path"] == "/tmp/x.yaml"
    assert out["dc"] == {"a": [None, 1.0], "b": None}
    assert out["tuple"] == [1, 2.0, None] and out["3"] == "int key"
    assert out["pose"] == {"position": [1.0, 2.0, 3.0], "quat_xyzw": [0.0, 0.0, 0.0, 1.0]}


def test_unknown_objects_strict_and_lenient() -> None:
    class Odd:
        def __repr__(self) -> str:
            return "<odd>"

    assert to_jsonable({"x": Odd()}) == {"x": "<odd>"}
    with pytest.raises(TypeError):
        to_jsonable({"x": Odd()}, strict=True)


def test_write_is_atomic_when_the_disk_fails_mid_write(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import explore.io

    path = tmp_path / "result.json"
    write_result_json(path, {"status": "success", "n": 1})
    before = path.read_bytes()

    def broken_fsync(fd: int) -> None:  # the temporary file is written, then the disk fails
        raise OSError("disk full")

    monkeypatch.setattr(explore.io.os, "fsync", broken_fsync)
    with pytest.raises(OSError, match="disk full"):
        write_result_json(path, {"status": "failure", "n": 2})
    assert path.read_bytes() == before
    assert json.loads(before)["n"] == 1
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]  # no temp file left


def test_write_keeps_old_file_when_conversion_fails(tmp_path: Path) -> None:
    path = tmp_path / "result.json"
    write_result_json(path, {"a": 1})

    class Odd:
        pass

    with pytest.raises(TypeError):
        write_result_json(path, RunResultLike({"bad": Odd()}))
    assert json.loads(path.read_text()) == {"a": 1}
    assert [p.name for p in tmp_path.iterdir()] == ["result.json"]


class RunResultLike:
    """An object whose to_dict raises during conversion (strictly), for the test above."""

    def __init__(self, d: dict) -> None:
        self.d = d

    def to_dict(self) -> dict:
        return to_jsonable(self.d, strict=True)


def test_write_creates_folder_and_replaces(tmp_path: Path) -> None:
    path = tmp_path / "runs" / "001" / "result.json"
    write_result_json(path, {"v": 1})
    write_result_json(path, {"v": 2, "x": math.nan})
    assert json.loads(path.read_text()) == {"v": 2, "x": None}
    assert sorted(p.name for p in path.parent.iterdir()) == ["result.json"]


def test_run_result_round_trip(tmp_path: Path) -> None:
    plan = tmp_path / "plan.yaml"
    plan.write_text("name: explore_box\n")
    skill = tmp_path / "skills" / "follow_edge.yaml"
    skill.parent.mkdir()
    skill.write_text("name: follow_edge\n")
    est = ShapeEstimate(
        contacts=contacts(),
        edges=[{"start": np.array([0.5, 0.0, 0.1]), "end": [0.6, 0.0, 0.1], "source": "follow_edge"}],
        corners=[[0.6, 0.0, 0.1]],
        scores={"xy_2point": 8.5, "z_2point": None, "xy_local": np.float64(9.0), "z_local": math.nan},
        values={"radius_m": np.float64(0.05), "region_class": "edge"},
    )
    res = RunResult.from_run(
        "success", estimate=est, seed=42, plan="explore_box", files=[plan, skill],
        files_relative_to=tmp_path, sim_time_s=12.5, wall_time_s=5.0,
        recognition={"best": "box", "scores": np.array([0.9, 0.1])},
    )
    assert res.counts == {"ts": 1, "fts": 1}
    assert res.max_force_n == 7.0
    assert res.real_time_factor == pytest.approx(2.5)
    assert res.file_versions == {"plan.yaml": file_sha256(plan),
                                 "skills/follow_edge.yaml": file_sha256(skill)}

    path = write_result_json(tmp_path / "result.json", res)
    raw = json.loads(path.read_text())
    assert raw["status"] == "success" and raw["seed"] == 42 and raw["plan"] == "explore_box"
    assert raw["timings"] == {"sim_time_s": 12.5, "wall_time_s": 5.0, "real_time_factor": 2.5}
    assert raw["alignment"] == {"xy_2point": 8.5, "z_2point": None, "xy_local": 9.0, "z_local": None}
    assert raw["estimates"]["edges"][0]["start"] == [0.5, 0.0, 0.1]
    assert raw["estimates"]["values"] == {"radius_m": 0.05, "region_class": "edge"}
    assert raw["recognition"] == {"best": "box", "scores": [0.9, 0.1]}
    assert raw["contacts"][1]["sigma_m"] is None  # NaN → null
    assert raw["schema_version"] == results.SCHEMA_VERSION

    back = read_result_json(path)
    assert back.to_dict() == res.to_dict()
    c0, c1 = back.contacts
    assert c0 == est.contacts[0]  # exact round trip
    assert c1.kind is ContactKind.FTS and math.isnan(c1.sigma_m) and not c1.safe
    assert np.array_equal(c1.position_w, est.contacts[1].position_w)


def test_status_is_checked() -> None:
    with pytest.raises(ValueError, match="status"):
        RunResult(status="ok")  # type: ignore[arg-type]
    for s in ("success", "degraded", "failure", "timeout", "interrupted", "error"):
        assert RunResult(status=s).to_dict()["status"] == s  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="status"):
        RunResult(status="failed")  # type: ignore[arg-type]  # schema 2's word for error
    r = RunResult(status="error", reason="SimulationError: arm exploded")
    assert r.to_dict()["timings"]["real_time_factor"] is None
    assert r.to_dict()["counts"] == {"ts": 0, "fts": 0}


@pytest.mark.parametrize("status, reason, now", [
    ("failed", "RuntimeError: simulated crash", "error"),
    ("interrupted", "sim-time limit of 10 s reached", "timeout"),
    ("interrupted", "interrupted by the user (Ctrl-C)", "interrupted"),
    ("failure", "find_edge: nothing within reach", "failure"),
])
def test_a_schema_2_result_reads_with_todays_status(tmp_path, status: str, reason: str, now: str) -> None:
    path = tmp_path / "result.json"
    path.write_text(json.dumps({"schema_version": 2, "status": status, "reason": reason}))
    back = read_result_json(path)
    assert back.status == now and back.reason == reason
    assert back.schema_version == (results.SCHEMA_VERSION if now != status else 2)


def finite_result() -> RunResult:
    """A run with both kinds of contact, trips and estimates, every float finite (NaN is
    written ``null`` and reads back NaN, which equals nothing)."""
    ts, _ = contacts()
    fts = Contact(time_s=0.75, kind=ContactKind.FTS, position_w=[0.52, 0.01, 0.1], normal_w=[0.0, 1.0, 0.0],
                  force_n=7.0, position_pad_m=[0.026, 0.0], sigma_m=0.004, safe=False, features={"side": "+x"})
    est = ShapeEstimate(contacts=[ts, fts], edges=[{"start": np.array([0.5, 0.0, 0.1]), "end": [0.6, 0.0, 0.1]}],
                        corners=[[0.6, 0.0, 0.1]], scores={"xy_2point": 8.5, "z_2point": None},
                        values={"radius_m": np.float64(0.05)})
    trip = {"skill": "press", "primitive": None, "state": "press", "time_s": 1.5, "kind": "force", "reason": "F/T"}
    return RunResult.from_run("success", estimate=est, seed=4, plan="explore_box", sim_time_s=12.5, wall_time_s=5.0,
                              first_tick_wall_s=1.25, recognition={"best": "box"}, extra={"rrd": None},
                              safety_trips=[trip])


def test_from_dict_inverts_to_dict_on_a_result_with_contacts() -> None:
    r = finite_result()
    assert r.status == "degraded" and r.counts == {"ts": 1, "fts": 1}
    back = RunResult.from_dict(json.loads(json.dumps(r.to_dict(), allow_nan=False)))
    assert back == r
    assert all(isinstance(c, Contact) for c in back.contacts)
    assert json.dumps(back.to_dict()) == json.dumps(r.to_dict())  # the same text, key order too


def test_a_bad_status_is_one_line_naming_the_statuses() -> None:
    for bad in ("ok", "failed", None):
        with pytest.raises(ValueError) as err:
            RunResult(status=bad)  # type: ignore[arg-type]
        assert str(err.value) == f"status must be one of {results.RUN_STATUSES}, got {bad!r}"
    with pytest.raises(ValueError, match=r"^status must be one of .*, got 'nope'$"):
        RunResult.from_dict({"schema_version": 3, "status": "nope"})
    assert RunResult("timeout").status == "timeout"  # status may come first, as for the dataclass it was


def test_a_malformed_contact_names_its_index() -> None:
    ts = contacts()[0]
    with pytest.raises(ValueError) as err:
        RunResult.from_dict({"status": "success", "contacts": [ts.to_dict(), ts.to_dict(), {"kind": "TS"}]})
    assert str(err.value) == "contacts[2]: not a contact (missing key 'time_s')"
    with pytest.raises(ValueError, match=r"^contacts\[1\]: expected a Contact or its dict, got int$"):
        RunResult(status="success", contacts=[ts, 3])  # type: ignore[list-item]


def test_other_bad_fields_are_one_line_too() -> None:
    with pytest.raises(ValueError, match=r"^RunResult seed: input should be a valid integer"):
        RunResult(status="success", seed="four")  # type: ignore[arg-type]
    with pytest.raises(TypeError, match=r"^RunResult sim_time: extra inputs are not permitted$"):
        RunResult(status="success", sim_time=2.0)  # type: ignore[call-arg]
    with pytest.raises(TypeError, match=r"^RunResult status: field required$"):
        RunResult()  # type: ignore[call-arg]


def test_the_json_schemas_of_the_model_and_of_result_json() -> None:
    model = RunResult.model_json_schema()
    assert model["required"] == ["status"] and "sim_time_s" in model["properties"]
    assert model["properties"]["status"]["enum"] == list(results.RUN_STATUSES)
    json.dumps(model, allow_nan=False)
    schema = results.result_json_schema()
    r = finite_result()
    r.max_force_n = math.nan  # written null: the file's schema allows it
    d = r.to_dict()
    assert list(schema["properties"]) == list(d)  # result.json's keys, in its order
    assert sorted(schema["properties"]["timings"]["properties"]) == sorted(d["timings"])
    jsonschema = pytest.importorskip("jsonschema")
    jsonschema.validate(d, schema)
    jsonschema.validate(RunResult(status="error").to_dict(), schema)
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({**d, "contacts": [{"kind": "TS"}]}, schema)
