"""The numba kernels' first-run compile: said before it happens, measured when it does.

The 1 kHz loop runs in numba kernels (the Cartesian controller, the tactile features, the
safety check, the simulated tactile array and F/T sensor: :data:`KERNEL_MODULES`), all
``njit(cache=True)``. A later process loads them from numba's cache in well under a second;
the first run on a machine — or the first after a kernel module changed, or with another
``NUMBA_CACHE_DIR`` — compiles them, which takes about a minute (measured on this project's
2-core machine: :data:`MEASURED_COMPILE_S`; a 1 s run took 81 s instead of 3 s). :func:`announce_compile` says so on stderr before the
run starts, only when the cache is cold: for each kernel module it asks numba's own cache
locator where the module's index files are and whether one holds an entry for this machine
(a stale index — the source changed since — counts as none). The estimate is the last full
compile measured on this machine (:class:`CompileTimer`, kept in
``user_cache_dir() / "compile_times.json"``), else :data:`MEASURED_COMPILE_S`.

Ahead-of-time compilation (``numba.pycc``) is deprecated in numba and would tie the package
to one CPU; the cache is the supported way, so the wait stays, once, announced.
"""
from __future__ import annotations

import importlib
import json
import os
import sys
import time
from pathlib import Path
from types import TracebackType
from typing import Any, Sequence, TextIO

from explore.app.progress import user_cache_dir
from explore.io import write_json

__all__ = ["KERNEL_MODULES", "OCCASIONAL_KERNEL_MODULES", "MEASURED_COMPILE_S", "kernel_modules",
           "cache_enabled_dispatchers", "cold_modules", "compile_estimate_s", "announce_compile",
           "CompileTimer", "compile_times_path"]

#: the modules whose kernels every simulated run compiles (checked with a fresh
#: NUMBA_CACHE_DIR: ``explore run default`` writes index files for these five and no other)
KERNEL_MODULES: tuple[str, ...] = (
    "explore.haptic._kernels",
    "explore.haptic._tactile_kernels",
    "explore.haptic.safety",
    "sim.tactile_array",
    "sim.ft_sensor",
)
#: cached kernels that only some commands compile (naming by pressing, ``bench bow``): not
#: announced, or every other run would say "compiling" for a kernel it never calls
OCCASIONAL_KERNEL_MODULES: tuple[str, ...] = ("explore.recognize.bow_sift_kernel",)
#: the wall time of the full compile of :data:`KERNEL_MODULES`, s: 79.5 s measured with
#: :class:`CompileTimer` (``explore run default --max-sim-time 1``, an empty NUMBA_CACHE_DIR,
#: numba 0.68.1) on this project's 2-core machine while busy (load average 5; the process's
#: CPU time was 45 s); the estimate until a machine has measured its own
MEASURED_COMPILE_S = 80.0

_TACTILE = "explore.haptic._tactile_kernels"


def compile_times_path() -> Path:
    """Where the measured compile time is kept."""
    return user_cache_dir() / "compile_times.json"


def kernel_modules() -> tuple[str, ...]:
    """:data:`KERNEL_MODULES` without the tactile kernels when ``EXPLORE_TACTILE_JIT=0``
    (the Python reference runs instead, nothing of it is compiled)."""
    off = os.environ.get("EXPLORE_TACTILE_JIT", "1").strip().lower() in ("0", "false", "no", "off")
    return tuple(m for m in KERNEL_MODULES if not (off and m == _TACTILE))


def cache_enabled_dispatchers(module: Any) -> list[Any]:
    """The ``njit(cache=True)`` dispatchers defined in ``module`` (not those it imports, not
    ``inline="always"`` ones, which are compiled into their callers and have no cache of their
    own); none under ``NUMBA_DISABLE_JIT=1``."""
    from numba.core.caching import NullCache  # deferred: numba: heavy, loaded only when kernels are checked
    from numba.core.dispatcher import Dispatcher  # deferred: numba: heavy, loaded only when kernels are checked

    out = []
    for obj in vars(module).values():
        if (isinstance(obj, Dispatcher) and getattr(obj.py_func, "__module__", None) == module.__name__
                and not isinstance(getattr(obj, "_cache", None), (NullCache, type(None)))
                and obj.targetoptions.get("inline", "never") != "always"):
            out.append(obj)
    return out


def _is_cached(dispatcher: Any) -> bool:
    """Whether numba's cache index of ``dispatcher`` holds an entry for this machine's code
    generator (its CPU name and features). The index is the one numba itself would load:
    missing, from another numba version or older than the source file, it holds nothing."""
    overloads = dispatcher._cache._cache_file._load_index()
    magic = dispatcher.targetctx.codegen().magic_tuple()
    return any(isinstance(key, tuple) and len(key) > 1 and key[1] == magic for key in overloads)


def cold_modules(modules: Sequence[str] | None = None) -> list[str]:
    """The modules of ``modules`` (default :func:`kernel_modules`) none of whose cached
    dispatchers has a cache entry for this machine: their kernels will be compiled."""
    cold = []
    for name in modules if modules is not None else kernel_modules():
        found = cache_enabled_dispatchers(importlib.import_module(name))
        if found and not any(_is_cached(d) for d in found):
            cold.append(name)
    return cold


def _read_times(path: Path) -> dict[str, Any]:
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return doc if isinstance(doc, dict) else {}


def compile_estimate_s(path: Path | None = None) -> tuple[float, bool]:
    """``(seconds, measured_here)``: the last full compile this machine measured (for this
    numba version) or :data:`MEASURED_COMPILE_S`."""
    import numba  # deferred: numba: heavy, loaded only when kernels are checked

    doc = _read_times(path if path is not None else compile_times_path())
    value = doc.get("full_compile_s")
    if doc.get("numba") == numba.__version__ and isinstance(value, (int, float)) and value > 0:
        return float(value), True
    return MEASURED_COMPILE_S, False


def announce_compile(modules: Sequence[str] | None = None, *, stream: TextIO | None = None,
                     times_path: Path | None = None) -> list[str]:
    """Say on ``stream`` (default stderr) that the kernels are about to be compiled, when
    any of ``modules`` (default :func:`kernel_modules`) is cold; returns the cold ones."""
    mods = tuple(modules) if modules is not None else kernel_modules()
    cold = cold_modules(mods)
    if cold:
        _say(cold, mods, stream, times_path)
    return cold


def _say(cold: Sequence[str], modules: Sequence[str], stream: TextIO | None, times_path: Path | None) -> None:
    seconds, measured = compile_estimate_s(times_path)
    where = "last measured on this machine" if measured else "as measured on a 2-core machine"
    what = "numba kernels" if len(cold) == len(modules) else "numba kernels of " + ", ".join(cold)
    up_to = "" if len(cold) == len(modules) else "up to "
    took = f"{seconds:.0f}" if seconds >= 10 else f"{seconds:.1f}"
    print(f"explore: compiling {what}, once: {up_to}~{took} s ({where}; later runs load them "
          "from numba's cache)", file=stream if stream is not None else sys.stderr, flush=True)


class CompileTimer:
    """Times numba's compiling inside the ``with`` block (numba's ``numba:compile`` events,
    nested ones counted once). With ``announce``, the first compile prints
    :func:`announce_compile`'s line just before it starts — after the command's input has
    been checked, so a bad command line stays one error line — if the cache check on entry
    found a cold module. When every one of ``modules`` was cold on entry and is warm on exit,
    the time is kept as this machine's full-compile figure (:func:`compile_estimate_s`).
    ``seconds``: what was measured (0 without a compile)."""

    def __init__(self, modules: Sequence[str] | None = None, *, announce: bool = False,
                 stream: TextIO | None = None, times_path: Path | None = None) -> None:
        self.modules = tuple(modules) if modules is not None else kernel_modules()
        self.path = times_path if times_path is not None else compile_times_path()
        self.announce = announce
        self.stream = stream
        self.seconds = 0.0
        self.recorded = False
        self.announced = False
        self._cold: list[str] = []
        self._depth = 0
        self._t0 = 0.0
        self._listener: Any = None

    def _on_start(self) -> None:
        if self._depth == 0:
            if self.announce and self._cold and not self.announced:
                self.announced = True
                _say(self._cold, self.modules, self.stream, self.path)
            self._t0 = time.perf_counter()
        self._depth += 1

    def _on_end(self) -> None:
        self._depth -= 1
        if self._depth == 0:
            self.seconds += time.perf_counter() - self._t0

    def __enter__(self) -> "CompileTimer":
        from numba.core import event  # deferred: numba: heavy, loaded only when a compile is timed

        class Listener(event.Listener):
            def on_start(_, ev: Any) -> None:
                self._on_start()

            def on_end(_, ev: Any) -> None:
                self._on_end()

        self._cold = cold_modules(self.modules)
        self._listener = Listener()
        event.register("numba:compile", self._listener)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        import numba  # deferred: numba: heavy, loaded only when a compile is timed
        from numba.core import event  # deferred: numba: heavy, loaded only when a compile is timed

        event.unregister("numba:compile", self._listener)
        all_cold = len(self._cold) == len(self.modules) > 0
        if all_cold and self.seconds > 0 and not cold_modules(self.modules):
            try:
                self.path.parent.mkdir(parents=True, exist_ok=True)
                write_json(self.path, {"full_compile_s": round(self.seconds, 3), "numba": numba.__version__,
                                       "python": sys.version.split()[0], "modules": list(self.modules),
                                       "recorded": time.strftime("%Y-%m-%dT%H:%M:%S")})
                self.recorded = True
            except OSError:  # a cache: not worth failing the run for
                pass
