"""A Meshcat server on 127.0.0.1 that is always stopped: :func:`meshcat_server` (a context manager).

meshcat 0.3.2 runs its zmq / web server as a child process (zmq port 6000 and up, web port 7000 and
up) and has no ``Visualizer.close``; a server left behind keeps the ports. Its web server also
listens on every interface (tornado ``listen(port)``), although the URL it prints says 127.0.0.1.
So the playback starts the server itself, with the web server bound to 127.0.0.1, connects a
``meshcat.Visualizer`` to it, and on exit kills and reaps the child and closes the zmq socket with
linger 0; a SIGTERM while the context is open becomes ``SystemExit``, so that happens then too.
The child is not detached (same session and process group, so Ctrl-C reaches it) and, on Linux,
asks the kernel to end it when its parent dies (``PR_SET_PDEATHSIG``): a ``kill -9`` of jaxpne
leaves no server behind.
Never call ``vis.wait()``: later commands hang.

WORKAROUND(meshcat 0.3.2): its ``ViewerWindow.send`` packs every command with ``umsgpack``, pure
Python: the animation of a 10^4-step plan (tens of millions of values) takes minutes to pack. The
visualizer this module yields sends with the C ``msgpack`` packer instead, which writes the same
bytes for the values meshcat sends (``tests/test_playback_motion.py`` checks that on an animation).
"""

from __future__ import annotations

import contextlib
import functools
import io
import os
import signal
import subprocess
import sys
import threading
from collections.abc import Iterator

LOOPBACK = "127.0.0.1"

# meshcat's own server entry point, with tornado's listen() defaulting to the loopback address
_SERVER_MAIN = f"""
import tornado.web
_listen = tornado.web.Application.listen
def _listen_loopback(self, port, address=None, **kwargs):
    return _listen(self, port, address or {LOOPBACK!r}, **kwargs)
tornado.web.Application.listen = _listen_loopback
from meshcat.servers.zmqserver import main
main()
"""


def pack_command(command_data: dict) -> bytes:
    """The msgpack bytes of a lowered meshcat command (what ``umsgpack.packb`` gives, faster);
    meshcat's typed arrays are ``umsgpack.Ext`` values, packed as the same extension type."""
    import msgpack
    import umsgpack

    def ext(value):
        if isinstance(value, umsgpack.Ext):
            return msgpack.ExtType(value.type, value.data)
        raise TypeError(f"meshcat command holds a {type(value).__name__}")

    return msgpack.packb(command_data, use_bin_type=True, default=ext)


def send_packed(window, command) -> None:
    """meshcat's ``ViewerWindow.send``, packed by :func:`pack`."""
    data = command.lower()
    window.zmq_socket.send_multipart([data["type"].encode("utf-8"), data["path"].encode("utf-8"), pack_command(data)])
    window.zmq_socket.recv()


def _raise_system_exit(signum, frame):
    raise SystemExit(128 + signum)


_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _die_with_parent(parent_pid: int):
    """``preexec_fn`` of the server child: SIGTERM when the parent dies (Linux; elsewhere a no-op)."""
    def setup():
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
        except (OSError, AttributeError):
            return
        if os.getppid() != parent_pid:  # the parent died before prctl took effect
            os._exit(1)
    return setup


def start_server_process(timeout_s: float = 30.0) -> tuple[subprocess.Popen, str, str]:
    """Start the server child; returns ``(process, zmq_url, web_url)`` once it printed both URLs."""
    proc = subprocess.Popen([sys.executable, "-u", "-c", _SERVER_MAIN], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, env=dict(os.environ),
                            preexec_fn=_die_with_parent(os.getpid()))
    urls = {}
    timer = threading.Timer(timeout_s, proc.kill)  # a server that never answers must not hang us
    timer.start()
    try:
        for raw in proc.stdout:
            key, _, value = raw.decode("utf-8", "replace").strip().partition("=")
            if key in ("zmq_url", "web_url"):
                urls[key] = value
            if len(urls) == 2:
                break
    finally:
        timer.cancel()
    if len(urls) != 2:
        proc.kill()
        proc.wait()
        proc.stdout.close()
        raise RuntimeError(f"the Meshcat server did not start (exit code {proc.returncode})")
    return proc, urls["zmq_url"], urls["web_url"]


def stop_server(vis, proc: subprocess.Popen | None) -> None:
    """Stop the server child (idempotent) and close ``vis``'s zmq socket."""
    if proc is not None:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        if proc.stdout is not None:
            proc.stdout.close()
    socket = getattr(getattr(vis, "window", None), "zmq_socket", None)
    if socket is not None and not socket.closed:
        socket.close(linger=0)


@contextlib.contextmanager
def meshcat_server() -> Iterator[object]:
    """Yield a ``meshcat.Visualizer`` on a fresh local server; the server is stopped on exit, whatever happens.

    ``vis.url()`` is the live viewer (``http://127.0.0.1:7000/static/`` or the next free port);
    ``vis.window.server_proc`` is the server child.
    """
    import meshcat

    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_system_exit) if in_main_thread else None
    proc = vis = None
    try:
        proc, zmq_url, _ = start_server_process()
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL; callers report it
            vis = meshcat.Visualizer(zmq_url=zmq_url)
        vis.window.server_proc = proc
        vis.window.send = functools.partial(send_packed, vis.window)
        yield vis
    finally:
        stop_server(vis, proc)
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)
