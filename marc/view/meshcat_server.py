"""The meshcat server, on loopback only, tied to the life of the process that starts it.

meshcat 0.3.2's own launcher (``meshcat.servers.zmqserver``) binds its web server (tornado)
to every interface (``Application.listen(port)`` with no address: 0.0.0.0 and ::), whatever
``host`` says, and starts it in a new session that outlives its parent: after SIGTERM,
SIGHUP or SIGKILL of the viewer, the server is orphaned and keeps serving the scene to the
network. :func:`start` runs this module instead (``python -m marc.view.meshcat_server``), which
uses meshcat's own :class:`ZMQWebSocketBridge` with

* the web server bound to the one loopback address asked for (``127.0.0.1`` or ``::1``),
  and the ZMQ socket the viewer talks to on ``127.0.0.1``, nothing else;
* death with its parent on Linux: ``prctl(PR_SET_PDEATHSIG, SIGKILL)`` (:mod:`marc.system.process`,
  first thing in the child), so the kernel kills the server when the process that started
  it dies, on any signal including SIGKILL. A parent that died before the ``prctl`` call is
  caught by comparing ``getppid()`` with the pid it passed. The signal is sent when the
  *thread* that started the child exits, so a viewer must be created by a thread that
  outlives it (marc creates it on the main thread). Elsewhere (no ``prctl``) the server
  watches its stdin, a pipe from the parent, and exits at end of file, which is also when
  the parent dies.

The server prints ``zmq_url=...`` and ``web_url=...`` on stdout, as meshcat's does, then
nothing more on stdout.

The page it serves is meshcat's with :data:`LABELS` added, as
:meth:`marc.view.viewer.Viewer.static_html`
adds it to the self-contained page: the name of each controller on its bench, as text.
"""

from __future__ import annotations

import argparse
import os
import select
import subprocess
import sys
import tempfile
import threading
import time
from typing import Sequence

from marc.system.process import die_with_parent

__all__ = ["LOOPBACK", "HOSTS", "LABELS", "with_labels", "ServerProcess", "start", "main"]

LOOPBACK = ("127.0.0.1", "::1")
"""The addresses the web server may listen on."""

HOSTS = r"(127\.0\.0\.1|localhost|\[::1\])"
"""The Host names the web server answers (without the port); any other gets 403."""

LABELS = """<style>
.marc-label {position:absolute; transform:translate(-50%, 0); pointer-events:none;
  font:13px sans-serif; white-space:nowrap; background:rgba(255,255,255,0.85);
  border-left:6px solid; border-radius:3px; padding:2px 6px}
</style>
<script>
// marc: a text label on each bench (a child of /meshcat/marc with the property marc_colour),
// kept at the bench's marc_label_at point as the camera moves, with |error| of its bar.
(function () {
  var point = new MeshCat.THREE.Vector3(), labels = {};
  function place() {
    requestAnimationFrame(place);
    var top = viewer.scene_tree.children["meshcat"];
    var root = top && top.children["marc"];
    if (!root) return;
    var scale = root.object.marc_error_scale, canvas = viewer.renderer.domElement;
    root.object.updateMatrixWorld(true);
    for (var name in root.children) {
      var bench = root.children[name].object, bar = root.children[name].children["error"];
      if (bench.marc_colour === undefined) continue;
      var label = labels[name];
      if (!label) {
        label = labels[name] = document.createElement("div");
        label.className = "marc-label";
        label.style.borderColor = bench.marc_colour;
        label.appendChild(document.createElement("b")).textContent = name;
        label.appendChild(document.createElement("span"));
        document.body.appendChild(label);
      }
      if (scale > 0 && bar) {
        label.lastChild.textContent = "  |e| "
          + (1e3 * bar.object.scale.z / scale).toFixed(2) + " mrad";
      }
      point.fromArray(bench.marc_label_at).applyMatrix4(bench.matrixWorld).project(viewer.camera);
      label.style.left = ((point.x + 1) / 2 * canvas.clientWidth) + "px";
      label.style.top = ((1 - point.y) / 2 * canvas.clientHeight) + "px";
      label.style.display = point.z < 1 && bench.visible ? "" : "none";
    }
  }
  requestAnimationFrame(place);
})();
</script>
"""
"""HTML added at the end of meshcat's page: a label per bench (controller name, its colour,
the error its bar shows), placed where the camera sees the bench, moving with it."""


def with_labels(page: str) -> str:
    """A meshcat page ``page`` with :data:`LABELS` before its closing ``</body>``."""
    head, body_end, tail = page.rpartition("</body>")
    return head + LABELS + body_end + tail

_START_TIMEOUT = 60.0               # [s] for the server to print its URLs


def _check_host(host: str) -> str:
    if host not in LOOPBACK:
        raise ValueError(f"host {host!r}: the viewer listens on loopback only "
                         f"({' or '.join(LOOPBACK)})")
    return host


class ServerProcess:
    """A running server: its process and URLs.

    Parameters
    ----------
    proc : subprocess.Popen
        The server process.
    zmq_url : str
        Where the viewer sends scene commands (``tcp://127.0.0.1:PORT``).
    web_url : str
        The page a browser opens (``http://127.0.0.1:PORT/static/``).
    """

    def __init__(self, proc: subprocess.Popen, zmq_url: str, web_url: str) -> None:
        self.proc = proc
        self.zmq_url = zmq_url
        self.web_url = web_url

    @property
    def pid(self) -> int:
        """Process id of the server."""
        return self.proc.pid

    def stop(self) -> None:
        """Kill the server and wait for it (idempotent)."""
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        for stream in (self.proc.stdin, self.proc.stdout):
            if stream is not None and not stream.closed:
                stream.close()


def start(host: str = "127.0.0.1", timeout: float = _START_TIMEOUT) -> ServerProcess:
    """Start the meshcat server on loopback, as a child that dies with this process.

    Parameters
    ----------
    host : str
        ``127.0.0.1`` or ``::1``: the address the web server listens on.
    timeout : float
        Time to wait for the server to report its URLs [s].

    Returns
    -------
    ServerProcess

    Raises
    ------
    ValueError
        If ``host`` is not one of :data:`LOOPBACK`.
    RuntimeError
        If the server exits or stays silent before reporting its URLs (with the last line
        it wrote on stderr).
    """
    _check_host(host)
    # The server's stderr (port retries, websocket open/close lines) goes to a file, not a
    # pipe nobody reads, which would block the server once 64 KiB of it piled up.
    with tempfile.TemporaryFile() as errors:
        proc = subprocess.Popen(
            [sys.executable, "-u", "-m", "marc.view.meshcat_server", "--host", host,
             "--parent-pid", str(os.getpid())],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=errors,
            start_new_session=True)         # Ctrl-C in the terminal goes to marc, not to it
        # Read the two URL lines from the pipe itself, with a deadline: a buffered
        # readline could take both at once and leave select waiting for a third.
        out, fd = b"", proc.stdout.fileno()
        deadline = time.monotonic() + timeout
        while out.count(b"\n") < 2:
            left = deadline - time.monotonic()
            ready = left > 0 and select.select([fd], [], [], left)[0]
            data = os.read(fd, 4096) if ready else b""
            if not data:
                proc.kill()
                proc.wait()
                errors.seek(0)
                tail = [t for t in errors.read().decode("utf-8", "replace").splitlines() if t]
                proc.stdout.close()
                proc.stdin.close()
                raise RuntimeError("the meshcat server "
                                   + ("did not start in time" if not ready else "exited")
                                   + (f": {tail[-1]}" if tail else ""))
            out += data
        lines = out.decode("utf-8", "replace").splitlines()[:2]
    urls = dict(line.strip().split("=", 1) for line in lines)
    return ServerProcess(proc, urls["zmq_url"], urls["web_url"])


def _die_with_parent(parent_pid: int) -> None:
    """Arrange to die when the parent does (see the module docstring)."""
    if not die_with_parent(parent_pid):
        def watch() -> None:
            while sys.stdin.buffer.read(4096):
                pass
            os._exit(0)                                  # the parent's end is closed
        threading.Thread(target=watch, daemon=True).start()


def _bridge(host: str):
    """meshcat's ZMQ-websocket bridge with the web server on ``host`` only."""
    import tornado.ioloop
    import tornado.web
    from meshcat.servers import zmqserver as z
    from meshcat.servers.tree import SceneTree

    class Page(tornado.web.RequestHandler):
        def get(self) -> None:                              # meshcat's page with LABELS
            with open(os.path.join(z.VIEWER_ROOT, z.VIEWER_HTML)) as f:
                self.write(with_labels(f.read()))
            self.set_header("Cache-Control", "no-store")

    class Refused(tornado.web.RequestHandler):
        def prepare(self) -> None:                          # any method, any path
            self.set_status(403)
            self.finish("marc's viewer answers only 127.0.0.1, localhost and [::1]\n")

    class LoopbackBridge(z.ZMQWebSocketBridge):
        # The body of ZMQWebSocketBridge.__init__ (meshcat 0.3.2) without certificates and
        # ngrok, with an address for tornado's listen.
        def __init__(self) -> None:
            self.host = host
            self.websocket_pool = set()
            self.app = self.make_app()
            self.ioloop = tornado.ioloop.IOLoop.current()
            (self.zmq_socket, self.zmq_stream, self.zmq_url), _ = z.find_available_port(
                lambda port: self.setup_zmq(f"tcp://127.0.0.1:{port}"), z.DEFAULT_ZMQ_PORT)
            _, self.fileserver_port = z.find_available_port(
                lambda port: self.app.listen(port, address=host), z.DEFAULT_FILESERVER_PORT)
            shown = f"[{host}]" if ":" in host else host
            self.web_url = f"http://{shown}:{self.fileserver_port}/static/"
            self.tree = SceneTree()

        def make_app(self) -> tornado.web.Application:
            # Answered only for a Host of loopback: a page from elsewhere whose name was
            # rebound to 127.0.0.1 (DNS rebinding) sends its own name, and is refused.
            from tornado.routing import AnyMatches, HostMatches, Rule
            return tornado.web.Application([
                Rule(HostMatches(HOSTS), [
                    (r"/static/(?:index\.html)?", Page),
                    (r"/static/(.*)", z.StaticFileHandlerNoCache,
                     {"path": z.VIEWER_ROOT, "default_filename": z.VIEWER_HTML}),
                    (r"/", z.WebSocketHandler, {"bridge": self})]),
                Rule(AnyMatches(), [(r".*", Refused)])])

    return LoopbackBridge()


def main(argv: Sequence[str] | None = None) -> int:
    """Run the server (``python -m marc.view.meshcat_server``) until killed.

    Parameters
    ----------
    argv : sequence of str, optional
        ``--host ADDRESS --parent-pid PID``; ``sys.argv[1:]`` when None.

    Returns
    -------
    int
        Exit status (0 when the parent is already gone).
    """
    parser = argparse.ArgumentParser(prog="python -m marc.view.meshcat_server")
    parser.add_argument("--host", default="127.0.0.1", choices=LOOPBACK)
    parser.add_argument("--parent-pid", type=int, required=True)
    args = parser.parse_args(argv)
    _die_with_parent(args.parent_pid)
    bridge = _bridge(args.host)
    print(f"zmq_url={bridge.zmq_url}\nweb_url={bridge.web_url}", flush=True)  # one write
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)                       # nothing more on the pipe the parent stopped reading
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
