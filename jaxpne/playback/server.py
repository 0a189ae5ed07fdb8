"""A Meshcat server that is always stopped: :func:`meshcat_server` (a context manager).

meshcat 0.3.2 starts its zmq/web server as a child process (ports 6000 / 7000 and up, bound to
127.0.0.1) and has no ``Visualizer.close``; a server left behind keeps the ports. The context manager
kills the child, reaps it, closes the zmq socket with linger 0, and does so on SIGTERM too (turned into
``SystemExit`` while the context is open, so ``finally`` runs). Never call ``vis.wait()``: later
commands hang.
"""

from __future__ import annotations

import contextlib
import io
import signal
import threading
from collections.abc import Iterator


def _raise_system_exit(signum, frame):
    raise SystemExit(128 + signum)


def stop_server(vis) -> None:
    """Stop the server child of ``vis`` (idempotent) and close its zmq socket."""
    window = vis.window
    proc = getattr(window, "server_proc", None)
    if proc is not None:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        for pipe in (proc.stdout, proc.stderr):
            if pipe is not None:
                pipe.close()
        window.server_proc = None
    socket = getattr(window, "zmq_socket", None)
    if socket is not None and not socket.closed:
        socket.close(linger=0)


@contextlib.contextmanager
def meshcat_server() -> Iterator[object]:
    """Start a Meshcat server and yield a ``meshcat.Visualizer`` on it; stop it on exit, whatever happens."""
    import meshcat

    in_main_thread = threading.current_thread() is threading.main_thread()
    previous = signal.signal(signal.SIGTERM, _raise_system_exit) if in_main_thread else None
    vis = None
    try:
        with contextlib.redirect_stdout(io.StringIO()):  # meshcat prints its URL; callers report it
            vis = meshcat.Visualizer()
        yield vis
    finally:
        if vis is not None:
            stop_server(vis)
        if in_main_thread:
            signal.signal(signal.SIGTERM, previous)
