"""The methods as policies: what each does when the controller is trapped (and, in Threading, at a fixture's disc).

The interfaces are :class:`RegraspPolicy` (Alg. 1: Pulling, Untangle; ``base.py``) and :class:`ThreadingPolicy`
(Alg. 2; ``threading_base.py``). Ours, one module per method: ``signature.py`` (the paper's method and ropeplan's,
of both algorithms, and Always-Blocklist), ``signature_topo.py`` (ropeplan's with the topology term in MPPI's cost),
``no_signature.py``, ``tamp.py`` (TAMP5/TAMP50 of both) and ``wang.py``
(Wang et al.'s threading). ``plugins.py`` loads a user's policy (of either algorithm) from a ``module:Class``
or ``file.py:Class`` spec.
"""

from ropeplan.tasks.policies.base import PointReachingMethod, RegraspPolicy, TrapContext
from ropeplan.tasks.policies.no_signature import NoSignaturePolicy
from ropeplan.tasks.policies.plugins import is_plugin_spec, load_policy, make_policy
from ropeplan.tasks.policies.signature import (
    BLOCKLIST_RULES,
    SignatureMethod,
    SignaturePolicy,
    SignatureThreading,
    SignatureThreadingMethod,
    class_failed,
)
from ropeplan.tasks.policies.signature_topo import (
    SignatureTopoPolicy,
    SignatureTopoThreading,
    TopologyMethod,
    TopologyThreadingMethod,
)
from ropeplan.tasks.policies.tamp import TampMethod, TampPolicy, TampThreading, TampThreadingMethod
from ropeplan.tasks.policies.threading_base import ThreadingEpisode, ThreadingMethod, ThreadingPolicy
from ropeplan.tasks.policies.wang import WangMethod, WangThreading

__all__ = [
    "BLOCKLIST_RULES",
    "NoSignaturePolicy",
    "PointReachingMethod",
    "RegraspPolicy",
    "SignatureMethod",
    "SignaturePolicy",
    "SignatureThreading",
    "SignatureThreadingMethod",
    "SignatureTopoPolicy",
    "SignatureTopoThreading",
    "TampMethod",
    "TampPolicy",
    "TampThreading",
    "TampThreadingMethod",
    "ThreadingEpisode",
    "ThreadingMethod",
    "ThreadingPolicy",
    "TopologyMethod",
    "TopologyThreadingMethod",
    "TrapContext",
    "WangMethod",
    "WangThreading",
    "class_failed",
    "is_plugin_spec",
    "load_policy",
    "make_policy",
]
