"""The haptic layer: sensing and moving the pad, below the skills.

Perception: :mod:`~explore.haptic.tactile` (tactile frames to contact features),
:mod:`~explore.haptic.kinesthetic` (the wrist F/T sensor as a contact sensor),
:mod:`~explore.haptic.fusion` (both into one contact), :mod:`~explore.haptic.perception`
(the layer as one object a skill ticks), :mod:`~explore.haptic.health` and
:mod:`~explore.haptic.ft_zero` (faulty samples, the F/T zero), :mod:`~explore.haptic.calibration`
(calibrating a tactile matrix). Motion: :mod:`~explore.haptic.motion` (arm kinematics and the
Cartesian controller), with :mod:`~explore.haptic.safety` (limits checked at the control rate).
The compiled kernels are ``_kernels`` and ``_tactile_kernels``. Import the modules themselves;
this package re-exports nothing.
"""

__all__: list[str] = []
