"""The PyBullet simulation: the world, the arm with its pad, the sensors and the scenes.

:mod:`sim.world` (one client, one clock, one RNG), :mod:`sim.arm` (robot YAML files and the
generated URDF), :mod:`sim.robot` (``SimRobot``, the :class:`explore.robot.Robot` the runs use),
:mod:`sim.ft_sensor`, :mod:`sim.tactile_array` and :mod:`sim.foam` (the simulated sensors and
the pad), :mod:`sim.sensor_files` (sensor presets), :mod:`sim.objects`, :mod:`sim.bodies`,
:mod:`sim.scene` and :mod:`sim.truth` (objects, scene files and their exact geometry),
:mod:`sim.faults` (fault injection), :mod:`sim.testing_rig` (a pad on a test stand),
:mod:`sim.bow_objects` and :mod:`sim.bow_collect` (the bag-of-words dataset). The shipped YAML
files are in ``sim/robots``, ``sim/sensors``, ``sim/scenes`` and ``sim/objects``. Import the
modules themselves; this package re-exports nothing.
"""

__all__: list[str] = []
