"""gutopt: multi-robot cooperative pursuit with a Game-theoretic Utility Tree.

The decision layer (:mod:`gutopt.games`, :mod:`gutopt.tree`), the pursuit domain
(:mod:`gutopt.pursuit`), the Robotarium-faithful arena (:mod:`gutopt.arena`) and the
closed loop (:mod:`gutopt.episode`). Tracking and safety live in the stand-alone
packages :mod:`mpc` and :mod:`safety`.
"""

from __future__ import annotations

__version__ = "0.1.0"

__all__ = ["__version__"]
