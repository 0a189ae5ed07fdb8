"""Step-label panels rendered in a child process while the caller does other work.

A label panel (:func:`jaxpne.apps.playback.scene_graph.label_png`) is a pure function of its text:
25 ms of PIL drawing, quantizing and PNG compression each, about 3 s for the 115 distinct labels of
the b = 9 plan. ``jaxpne cell`` knows them once the plan is found and has the motion stage to run
before it draws them, so :class:`LabelPrefetch` renders them on the other core meanwhile; the
playback takes the finished bytes (:func:`jaxpne.apps.playback.scene_graph.draw_labels`) and renders
any label it lacks itself, so the page is the same whether the child finished, failed or never ran.
"""

from __future__ import annotations

import multiprocessing

from jaxpne.apps.playback.scene_graph import LabelText, label_png


def render_labels(labels: list[tuple[str, str]]) -> list[bytes]:
    """The PNG bytes of each ``(text, warning)`` label (what the child runs)."""
    return [label_png(text, warning) for text, warning in labels]


class LabelPrefetch:
    """The panels of ``labels`` being rendered by a child process (``spawn``: the parent may hold
    threads of OpenMP or torch that a fork would copy in a held state)."""

    def __init__(self, labels: list[LabelText]):
        self.labels = list(dict.fromkeys(labels))
        try:
            self._pool = multiprocessing.get_context("spawn").Pool(1)
        except OSError:  # no child to be had: the playback renders the labels itself
            self._pool = None
            return
        self._pending = self._pool.apply_async(render_labels, ([(label.text, label.warning) for label in self.labels],))

    def result(self) -> dict[LabelText, bytes]:
        """Label -> its PNG bytes once the child is done; empty if it failed (the playback then renders
        every label itself)."""
        if self._pool is None:
            return {}
        try:
            pngs = self._pending.get()
        except Exception:  # a child that could not start or died: only the speed-up is lost
            return {}
        finally:
            self.close()
        return dict(zip(self.labels, pngs))

    def close(self) -> None:
        """Stop the child, done or not (a run that ends before its playback does not wait for it)."""
        if self._pool is not None:
            self._pool.terminate()
            self._pool.join()
            self._pool = None
