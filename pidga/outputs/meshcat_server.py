"""A Meshcat server that pidga starts, reads and stops itself.

``meshcat.Visualizer()`` starts its own server with its output on pipes nobody reads: after a
few hundred browser connections those pipes fill and every call hangs, and a killed parent
leaves the server holding its ports. pidga instead runs this module as a child process
(``python -u -m pidga.meshcat_server``) with its output going to a log file, reads the URLs it
prints, and stops it by its own process handle.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from types import TracebackType

from pidga.exceptions import PidgaError


class ViewerError(PidgaError):
    """The viewer or its server could not be started or used."""


def _die_with_parent() -> None:
    """In the child, before exec: ask Linux to send SIGTERM when the parent dies, so a killed
    pidga never leaves a server holding its ports."""
    if sys.platform.startswith("linux"):
        import ctypes
        import signal

        try:
            ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
        except OSError:
            pass


class MeshcatServer:
    """A meshcat server child process.

    Args:
        port: Web port; ``None`` takes the first free one from 7000 (Meshcat's default).
        host: Interface the web server listens on.
        timeout: Seconds to wait for the server to report its URLs.

    Attributes:
        zmq_url: Where a ``meshcat.Visualizer`` connects.
        web_url: The page a browser opens; the URL that is actually serving.
    """

    def __init__(self, port: int | None = None, host: str = "127.0.0.1", timeout: float = 30.0) -> None:
        if port is not None and not 1 <= port <= 65535:
            raise ViewerError(f"--port: must be in 1-65535, got {port}")
        self._log = tempfile.NamedTemporaryFile(prefix="pidga-meshcat-", suffix=".log", delete=False)
        self.log_path = Path(self._log.name)
        self.keep_log = False
        cmd = [sys.executable, "-u", "-m", "pidga.outputs.meshcat_server", "--host", host]
        if port is not None:
            cmd += ["--port", str(port)]
        self.process = subprocess.Popen(
            cmd, stdout=self._log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL, preexec_fn=_die_with_parent
        )
        self.zmq_url = ""
        self.web_url = ""
        deadline = time.monotonic() + timeout
        try:
            while time.monotonic() < deadline:
                text = self.log_path.read_text(errors="replace")
                for line in text.splitlines():
                    if line.startswith("zmq_url="):
                        self.zmq_url = line.split("=", 1)[1].strip()
                    elif line.startswith("web_url="):
                        self.web_url = line.split("=", 1)[1].strip()
                    elif line.startswith("pidga-meshcat-error:"):
                        raise ViewerError(line.split(":", 1)[1].strip())
                if self.zmq_url and self.web_url:
                    return
                if self.process.poll() is not None:
                    self.keep_log = True
                    raise ViewerError(f"the meshcat server exited at start (log: {self.log_path})")
                time.sleep(0.05)
            self.keep_log = True
            raise ViewerError(f"the meshcat server did not start within {timeout:g} s (log: {self.log_path})")
        except BaseException:
            self.close()
            raise

    def close(self) -> None:
        """Stop the server (terminate, then kill), close its log and remove it (a log that
        explains a failure is kept and named in the error)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait(timeout=5)
        self._log.close()
        if self.keep_log is False:
            self.log_path.unlink(missing_ok=True)

    def __enter__(self) -> MeshcatServer:
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()


def _serve(argv: list[str] | None = None) -> int:
    """Run meshcat's ZMQ/WebSocket bridge in this process (the child side)."""
    parser = argparse.ArgumentParser(prog="python -m pidga.meshcat_server")
    parser.add_argument("--port", type=int, default=None)
    parser.add_argument("--host", default="127.0.0.1")
    args = parser.parse_args(argv)
    from meshcat.servers.zmqserver import ZMQWebSocketBridge

    class Bridge(ZMQWebSocketBridge):  # type: ignore[misc]
        """meshcat's bridge, with its web server bound to ``host`` only: meshcat itself calls
        ``listen(port)`` without an address, which listens on every interface."""

        def setup_zmq(self, url: str) -> object:
            # The command port takes scene commands from anyone who reaches it: it stays on
            # loopback whatever --host shares (the web page).
            return super().setup_zmq(url.replace(f"://{self.host}:", "://127.0.0.1:"))

        def make_app(self) -> object:
            app = super().make_app()
            listen = app.listen
            app.listen = lambda port, **kw: listen(port, address=self.host, **kw)
            return app

    try:
        bridge = Bridge(host=args.host, port=args.port)
    except OSError as exc:
        where = f"port {args.port}" if args.port is not None else "a port"
        print(f"pidga-meshcat-error: cannot listen on {where} ({exc.strerror or exc})", flush=True)
        return 2
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    try:
        bridge.run()
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(_serve())
