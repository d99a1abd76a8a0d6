"""The Rerun streams a process reuses: the pool of idle recording streams, the one blueprint
stream per application id, and closing a stream's file sink alone.

Two of these reach into rerun's native bindings (``rerun_bindings``), not its public API,
because the public calls leak: measured on rerun-sdk 0.47.0 (the pinned version), 300
recordings each saved to a file with a blueprint, one point and a close grow the process by
76 MB per 100 recordings with ``RecordingStream(...)``, ``send_blueprint`` and ``disconnect``,
and by 0.5 MB with the pool, the reused blueprint stream and ``finalize_deferred_sinks``
(the script is in ``docs/performance.md``, "Rerun streams"). Each private call falls back to the public
one when the bindings change."""
from __future__ import annotations

import rerun as rr
import rerun.blueprint as rrb

#: Idle recording streams by application id. rerun-sdk 0.41 keeps the native memory of every
#: RecordingStream it ever made, freed or not (~0.3 MB per stream plus ~1 MB per 1000 logged
#: rows, measured), so a process that records many runs (``explore bench soak``, batch runs)
#: grows without bound; a recorder that owns its stream takes an idle one from here and points
#: it at its own file. Rerun gives every stream of a process the same recording id unless told
#: otherwise, so reuse changes nothing in the files. A recorder with its own ``recording_id``
#: makes a fresh stream.
_STREAM_POOL: dict[str, list[rr.RecordingStream]] = {}


def _acquire_stream(app_id: str) -> rr.RecordingStream:
    idle = _STREAM_POOL.get(app_id)
    return idle.pop() if idle else rr.RecordingStream(app_id)


#: One blueprint stream per application id, for the same reason: ``send_blueprint`` makes a
#: new native blueprint stream on every call (~0.45 MB kept per call, measured).
_BLUEPRINT_STREAMS: dict[str, rr.RecordingStream] = {}


def _send_blueprint(rec: rr.RecordingStream, app_id: str, blueprint: rrb.Blueprint) -> None:
    """``rec.send_blueprint(blueprint, make_active=True, make_default=True)`` through a
    reused blueprint stream (rerun 0.41 internals; the public call when they change)."""
    try:  # private rerun modules: a rerun without them takes the public call below
        # deferred: rerun's private modules, optional: a rerun without them takes the public call
        import rerun_bindings as bindings

        # deferred: rerun's private modules, optional: a rerun without them takes the public call
        from rerun.recording_stream import RecordingStream

        stream = _BLUEPRINT_STREAMS.get(app_id)
        if stream is None:
            stream = RecordingStream._from_native(bindings.new_blueprint(
                application_id=app_id, make_default=False, make_thread_default=False,
                default_enabled=True))
            _BLUEPRINT_STREAMS[app_id] = stream
        stream.set_time("blueprint", sequence=0)
        blueprint.to_blueprint()._log_to_stream(stream)
        storage = stream.memory_recording().storage  # takes what was just logged
        bindings.send_blueprint(storage, True, True, recording=rec.to_native())
    except (ImportError, AttributeError, TypeError):  # pragma: no cover - another rerun version
        rec.send_blueprint(blueprint, make_active=True, make_default=True)


def _finalize_file(rec: rr.RecordingStream) -> None:
    """Close the file sink of ``rec`` (its footer written) and leave its streaming sinks on
    (``finalize_deferred_sinks``, rerun's ``RecordingStream.__exit__``; a rerun without it:
    ``disconnect``, which closes them all)."""
    try:
        # deferred: rerun's private modules, optional: a rerun without them takes the public call
        import rerun_bindings as bindings

        bindings.finalize_deferred_sinks(recording=rec.to_native())
    except (ImportError, AttributeError):  # pragma: no cover - another rerun version
        rec.disconnect()

