"""Vision-controlled linked multi-robot hose transport (thesis chapter 4, appendix C.4.3).

Modules: ``state`` (the shared geometry and state records), ``physics`` (the robots and the hose),
``camera`` (the overhead camera and its renderer), ``perception`` (Algorithm 4.1, eq. 4.2),
``control`` (Algorithm 4.2 and the robots' firmware), ``radio`` (Algorithm C.1), ``metrics``.
"""

from cinav.hose.state import HoseGeometry, HoseState

__all__ = ["HoseGeometry", "HoseState"]
