"""Benchmarks of ``explore bench <name>``, one module each (``bench/<name>.py``).

Each module measures one thing against a reference and returns a JSON-able report: the
simulation loop and a whole run against a bare PyBullet loop (:mod:`bench.sim`,
:mod:`bench.run`, :mod:`bench.floor`), the simulated sensors (:mod:`bench.sensor`,
:mod:`bench.contacts`, :mod:`bench.features`, :mod:`bench.calibration`), the paper's
experiments (:mod:`bench.edge`, :mod:`bench.edge_anywhere`, :mod:`bench.combined`,
:mod:`bench.bow`, :mod:`bench.interpret`), robustness (:mod:`bench.safety`, :mod:`bench.fuzz`,
:mod:`bench.soak`, :mod:`bench.replay`), batches (:mod:`bench.batch`); :mod:`bench.judge`
judges a run's estimates against the scene's truth.
"""

__all__: list[str] = []
