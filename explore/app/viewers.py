"""Live Rerun viewers of a run, beside its ``.rrd`` file: the sinks a recording streams to.

- ``spawn``: a native viewer started as its own process (``rerun``), the stream connects
  to it over gRPC (rerun's default address);
- ``connect=ADDRESS``: a viewer (or a Rerun relay) already running at a gRPC address,
  ``rerun+http://HOST:PORT/proxy`` (``/relay`` is the same). Nothing listening there is no
  error: a warning says so, Rerun tries for ~5 s when the stream is set up, buffers what is
  logged (a viewer started meanwhile gets it), and gives up at the end of the run (another
  warning; the file is complete either way: ~15 s of retries in all);
- ``serve_web``: Rerun's web viewer served from this process: a Rerun relay (a gRPC server
  holding what was logged, for viewers that connect late) and an HTTP server of the viewer's
  page, both on ``127.0.0.1`` (:class:`WebViewer`, one per process). They live as long as
  the process: ``explore run --serve-web`` keeps serving after the run until Ctrl-C.

Any of them combine with each other and with the ``.rrd`` file: the recording stream gets
one sink each (``RecordingStream.set_sinks``). At the end of the run the file sink alone is
finalised (``finalize_deferred_sinks``: its footer written, the file published) while a
served relay stays live.
"""
from __future__ import annotations

import logging
import signal
import socket
import threading
from dataclasses import dataclass
from typing import Any, TextIO
from urllib.parse import quote, urlsplit

import rerun as rr

from explore.errors import ConfigError, ExploreError

__all__ = ["DEFAULT_GRPC_URL", "WebViewer", "check_address", "live_sinks", "serve_web",
           "web_viewer", "stop_serving", "keep_serving"]

log = logging.getLogger(__name__)

#: where ``rerun`` (a spawned native viewer) listens by default
DEFAULT_GRPC_URL = "rerun+http://127.0.0.1:9876/proxy"
#: the web viewer's ports: its page on Rerun's default; its relay next to Rerun's default gRPC
#: port, which a viewer spawned beside it (``--spawn``) takes (a free port when one is in use)
DEFAULT_WEB_PORT = 9090
DEFAULT_RELAY_PORT = 9877


def check_address(address: str, option: str = "--connect") -> str:
    """``address`` if Rerun takes it as a gRPC address (``rerun+http://HOST:PORT/proxy``),
    else a one-line :class:`ConfigError` with Rerun's reason."""
    try:
        rr.GrpcSink(address)
    except Exception as exc:  # rerun's own check of the address (RuntimeError)
        raise ConfigError(f"{option}: {exc} (e.g. {DEFAULT_GRPC_URL})") from None
    return address


def _port_free(port: int, host: str = "127.0.0.1") -> bool:
    """Whether a server could listen on ``port`` (connections of an earlier server still
    closing, TIME_WAIT, do not count: servers bind with SO_REUSEADDR)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError:
            return False
    return True


def _free_port(preferred: int, host: str = "127.0.0.1") -> int:
    """``preferred`` when nothing listens there, else a port the system gives out as free."""
    if _port_free(preferred, host):
        return preferred
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


@dataclass
class WebViewer:
    """Rerun's web viewer served from this process (``serve_web_viewer``: the page, over
    HTTP at :attr:`url`) and the relay it reads (a ``RelayServerSink`` at :attr:`relay_uri`).

    A relay belongs to one recording stream: :meth:`sink` makes the relay of the next
    recording (the page reconnects to the same address), ending the previous one's; a
    recording that has ended stays served until :meth:`stop` or the end of the process.
    """

    host: str
    web_port: int
    grpc_port: int
    _stream: Any = None

    @property
    def relay_uri(self) -> str:
        return f"rerun+http://{self.host}:{self.grpc_port}/proxy"

    @property
    def url(self) -> str:
        """The page to open in a browser (it connects to the relay by itself)."""
        return f"http://{self.host}:{self.web_port}/?url={quote(self.relay_uri, safe='')}"

    def sink(self, stream: Any) -> Any:
        """The relay sink for ``stream`` (a ``rerun.RecordingStream``); the previous
        recording's relay is shut down first (it holds the port)."""
        self.stop()
        self._stream = stream
        return rr.RelayServerSink(self.host, self.grpc_port)

    def serves(self, stream: Any) -> bool:
        """Whether ``stream`` is the recording this viewer serves now."""
        return self._stream is not None and self._stream is stream

    def stop(self) -> None:
        """Shut the relay of the served recording down (the page stays, with nothing to show)."""
        stream, self._stream = self._stream, None
        if stream is not None:
            stream.disconnect()


_WEB: WebViewer | None = None


def serve_web(host: str = "127.0.0.1") -> WebViewer:
    """The process's :class:`WebViewer`, started on first use: the HTTP page on port 9090 (a
    free one when 9090 is taken), the relay's port chosen the same way from 9877."""
    global _WEB
    if _WEB is None:
        web_port = _free_port(DEFAULT_WEB_PORT, host)
        grpc_port = _free_port(DEFAULT_RELAY_PORT, host)
        if grpc_port == web_port:  # pragma: no cover - two free-port draws met
            grpc_port = _free_port(0, host)
        try:
            rr.serve_web_viewer(bind_ip=host, web_port=web_port, open_browser=False)
        except RuntimeError as exc:  # the port was taken since it was found free
            raise ExploreError(f"cannot serve the web viewer on {host}:{web_port}: {exc}") from None
        _WEB = WebViewer(host, web_port, grpc_port)
        log.info("Rerun web viewer at %s", _WEB.url)
    return _WEB


def web_viewer() -> WebViewer | None:
    """The process's web viewer, ``None`` until :func:`serve_web` started one."""
    return _WEB


def stop_serving() -> None:
    """Shut the web viewer's relay down (its page is served until the process ends)."""
    if _WEB is not None:
        _WEB.stop()


def keep_serving(out: TextIO) -> None:
    """After a run: keep the web viewer's relay and page up until Ctrl-C (a note on ``out``),
    then shut the relay down. Returns at once without a web viewer."""
    web = web_viewer()
    if web is None:
        return
    print(f"serving the recording at {web.url} until Ctrl-C", file=out, flush=True)
    # Ctrl-C ends the serving whatever SIGINT's disposition was at start (a process started
    # in the background of a non-interactive shell inherits it ignored: Python then never
    # raises KeyboardInterrupt, and the process would serve on after Ctrl-C)
    stop = threading.Event()
    previous = signal.signal(signal.SIGINT, lambda signum, frame: stop.set())
    try:
        while not stop.wait(0.2):
            pass
    finally:
        signal.signal(signal.SIGINT, previous)
        stop_serving()


def live_sinks(stream: Any, *, spawn: bool = False, connect: str | None = None,
               serve_web_viewer: bool = False) -> list[Any]:
    """The viewer sinks of ``stream``: a spawned native viewer's, a viewer's at ``connect``,
    this process's web viewer's relay (:func:`serve_web`). ``spawn`` starts the viewer now."""
    sinks: list[Any] = []
    urls: list[str] = []
    if spawn:
        rr.spawn(connect=False)
        urls.append(DEFAULT_GRPC_URL)
    if connect is not None:
        check_address(connect)
        if not _answers(connect):
            log.warning("nothing listens at %s (yet): Rerun keeps trying for a few seconds and "
                        "buffers what is logged; the .rrd file is written either way", connect)
        if _same_address(connect, DEFAULT_GRPC_URL) and spawn:
            log.info("--connect %s is the spawned viewer's address: one sink", connect)
        else:
            urls.append(connect)
    sinks += [rr.GrpcSink(u) for u in urls]
    if serve_web_viewer:
        sinks.append(serve_web().sink(stream))
    return sinks


def _answers(address: str, timeout_s: float = 1.0) -> bool:
    """Whether something accepts a TCP connection at ``address``'s host and port (true when
    the address names no port: Rerun's default then applies)."""
    parts = urlsplit(address)
    if parts.port is None or not parts.hostname:
        return True
    try:
        with socket.create_connection((parts.hostname, parts.port), timeout=timeout_s):
            return True
    except OSError:
        return False


def _same_address(a: str, b: str) -> bool:
    pa, pb = urlsplit(a), urlsplit(b)
    local = {"127.0.0.1", "localhost"}
    host_a, host_b = pa.hostname or "", pb.hostname or ""
    same_host = host_a == host_b or {host_a, host_b} <= local
    return same_host and pa.port == pb.port
