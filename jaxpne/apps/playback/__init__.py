"""Meshcat playback of plans: the two UR3e arms perform a found action sequence.

API: :func:`replay` (``jaxpne replay``), :func:`prepare` / :func:`publish` for custom viewers,
:func:`meshcat_server` (a server that is always stopped), :func:`load_plan`.
Modules: ``motion`` (plan -> keyframes, pure NumPy), ``scene_graph`` (Meshcat nodes), ``export``
(animation and HTML), ``server``, ``plan_input``, ``arm_chain``, ``cli``.
"""

from jaxpne.apps.playback.plan_input import load_plan, parse_plan
from jaxpne.apps.playback.replay import Playback, ReplayResult, prepare, publish, replay, static_page
from jaxpne.apps.playback.server import meshcat_server

__all__ = ["Playback", "ReplayResult", "load_plan", "meshcat_server", "parse_plan", "prepare", "publish",
           "replay", "static_page"]
