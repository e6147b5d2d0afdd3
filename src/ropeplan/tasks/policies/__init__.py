"""The methods of Alg. 1 as policies: what each does when the controller is trapped.

:class:`RegraspPolicy` is the interface (``base.py``); ours are ``signature.py`` (the paper's method, ropeplan's and
Always-Blocklist), ``no_signature.py`` and ``tamp.py``; ``plugins.py`` loads a user's from a ``module:Class`` or
``file.py:Class`` spec.
"""

from ropeplan.tasks.policies.base import BLOCKLIST_RULES, PointReachingMethod, RegraspPolicy, TrapContext
from ropeplan.tasks.policies.no_signature import NoSignaturePolicy
from ropeplan.tasks.policies.plugins import is_plugin_spec, load_policy, make_policy
from ropeplan.tasks.policies.signature import SignaturePolicy, class_failed
from ropeplan.tasks.policies.tamp import TampPolicy

__all__ = [
    "BLOCKLIST_RULES",
    "NoSignaturePolicy",
    "PointReachingMethod",
    "RegraspPolicy",
    "SignaturePolicy",
    "TampPolicy",
    "TrapContext",
    "class_failed",
    "is_plugin_spec",
    "load_policy",
    "make_policy",
]
