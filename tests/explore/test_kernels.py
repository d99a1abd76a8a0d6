"""The numba kernels' first-run compile (explore.app.kernels): announced with a cold cache,
silent with a warm one, measured when it happens. Each case runs in a fresh process with its
own NUMBA_CACHE_DIR (numba reads it when imported); a tiny kernel module keeps them cheap."""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
import textwrap
from pathlib import Path

from explore.app.kernels import MEASURED_COMPILE_S

ROOT = Path(__file__).resolve().parents[2]
TINY = '''
import numba


@numba.njit(cache=True)
def add_one(x):
    return x + 1
'''


def _python(code: str, tmp: Path, cache: Path) -> subprocess.CompletedProcess[str]:
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "PYTHONPATH": os.pathsep.join([str(ROOT), str(tmp)]),
           "XDG_CACHE_HOME": str(tmp / "xdg")}
    env.pop("NUMBA_DISABLE_JIT", None)
    return subprocess.run([sys.executable, "-c", textwrap.dedent(code)], capture_output=True, text=True,
                          env=env, cwd=tmp, timeout=300, check=True)


def test_the_compile_is_announced_when_it_starts_only_with_a_cold_cache(tmp_path: Path) -> None:
    (tmp_path / "tiny_kernels.py").write_text(TINY)
    cache, times = tmp_path / "numba", tmp_path / "times.json"
    compile_once = f'''
        import json, sys
        from pathlib import Path
        import tiny_kernels
        from explore.app.kernels import CompileTimer, announce_compile
        print("cold:", announce_compile(["tiny_kernels"], times_path=Path(r"{times}")), file=sys.stderr)
        with CompileTimer(["tiny_kernels"], announce=True, times_path=Path(r"{times}")) as t:
            print("entered", file=sys.stderr, flush=True)
            tiny_kernels.add_one(1)
        print(json.dumps({{"seconds": t.seconds, "recorded": t.recorded, "announced": t.announced}}))
    '''
    cold = _python(compile_once, tmp_path, cache)
    lines = cold.stderr.strip().splitlines()
    # the check says it, then the timer says it again only when numba starts compiling
    assert lines[0].startswith(f"explore: compiling numba kernels, once: ~{MEASURED_COMPILE_S:.0f} s "
                               "(as measured on a 2-core machine")
    assert lines[1] == "cold: ['tiny_kernels']" and lines[2] == "entered"
    assert lines[3] == lines[0] and len(lines) == 4
    out = json.loads(cold.stdout)
    assert out["recorded"] and out["announced"] and out["seconds"] > 0
    measured = json.loads(times.read_text())["full_compile_s"]
    assert measured == round(out["seconds"], 3)

    warm = _python(compile_once, tmp_path, cache)  # the same cache: loaded, not compiled
    assert warm.stderr.strip().splitlines() == ["cold: []", "entered"]
    assert json.loads(warm.stdout) == {"seconds": 0.0, "recorded": False, "announced": False}

    (tmp_path / "tiny_kernels.py").write_text(TINY + "\n# edited: numba's index is stale now\n")
    stale = _python(f'''
        from pathlib import Path
        from explore.app.kernels import announce_compile
        announce_compile(["tiny_kernels"], times_path=Path(r"{times}"))
    ''', tmp_path, cache)
    said = re.fullmatch(r"explore: compiling numba kernels, once: ~([0-9.]+) s \(last measured on this machine; "
                        r"later runs load them from numba's cache\)", stale.stderr.strip())
    assert said is not None, stale.stderr
    assert abs(float(said.group(1)) - measured) <= 0.05  # a tiny kernel's time, to 0.1 s


def test_the_run_kernels_are_cold_in_an_empty_numba_cache(tmp_path: Path) -> None:
    result = _python('''
        from explore.app.kernels import KERNEL_MODULES, announce_compile
        assert announce_compile() == list(KERNEL_MODULES)
    ''', tmp_path, tmp_path / "empty")
    assert result.stderr.strip().splitlines()[-1].startswith("explore: compiling numba kernels, once: ~")


def test_a_bad_plan_with_a_cold_cache_is_still_one_error_line(tmp_path: Path) -> None:
    """The notice comes with numba's first compile, after the plan was checked: bad input
    stays one line on stderr (explore bench fuzz)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "empty"), "PYTHONPATH": str(ROOT),
           "XDG_CACHE_HOME": str(tmp_path / "xdg")}
    r = subprocess.run([sys.executable, "-m", "explore.app.cli", "run", "nosuch_plan", "--out", str(tmp_path)],
                       capture_output=True, text=True, env=env, cwd=tmp_path, timeout=300)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("explore: error: ")


def test_every_cached_kernel_module_of_a_run_is_known() -> None:
    """Each module with cached numba kernels that a run or a plan's behaviours import is
    either announced (KERNEL_MODULES) or listed as compiled by some commands only."""
    import importlib

    import explore.app.run  # noqa: F401  - everything a run imports
    import planner.bow_behaviours  # noqa: F401
    import planner.recognition  # noqa: F401
    from explore.app.kernels import KERNEL_MODULES, OCCASIONAL_KERNEL_MODULES, cache_enabled_dispatchers

    for name in KERNEL_MODULES + OCCASIONAL_KERNEL_MODULES:
        importlib.import_module(name)
    ours = ("explore", "sim", "skills", "planner", "bench")
    found = {name for name, mod in list(sys.modules.items())
             if mod is not None and name.split(".")[0] in ours and cache_enabled_dispatchers(mod)}
    assert found == set(KERNEL_MODULES) | set(OCCASIONAL_KERNEL_MODULES)
