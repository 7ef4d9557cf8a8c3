"""The one ``load_policy``: a ``--model`` text -> a :class:`~uavpatrol.policy.base.Policy`.

``oracle`` is perception from the world's road map (:mod:`uavpatrol.policy.oracle`): at the
pose the drone reports (``oracle_at="telemetry"``, what a flight over any link flies) or at
the simulator's true pose (``oracle_at="truth"``, a simulator patrol's ceiling). Anything
else is a model file or RUN folder (:class:`uavpatrol.models.predictor.Predictor`: a RUN
folder, a ``.pt`` checkpoint or an ``.onnx`` file), flown through
:class:`~uavpatrol.policy.network.ModelPolicy` with the road-edge refinement ``edges``.
"""

from __future__ import annotations

from uavpatrol.errors import UserError
from uavpatrol.policy.base import Policy
from uavpatrol.policy.road_edges import DEFAULT_EDGE_REFINEMENT, EdgeRefinementConfig

ORACLE = "oracle"
ORACLE_POSES = ("telemetry", "truth")


def load_policy(spec: str, world=None, intra_op_threads: int | None = None,
                edges: EdgeRefinementConfig | None = DEFAULT_EDGE_REFINEMENT, oracle_at: str = "telemetry") -> Policy:
    """The policy ``spec`` names. ``world``: the road map the oracle reads (needed for it
    only); ``intra_op_threads``: ONNX Runtime's (None: its default); ``edges``: the
    road-edge refinement (None: the network's own answer). UserError naming a missing or
    bad model file, or an oracle without a world."""
    if oracle_at not in ORACLE_POSES:
        raise ValueError(f"oracle_at must be one of {ORACLE_POSES}, got {oracle_at!r}")
    if spec == ORACLE:
        if world is None:
            raise UserError("--model oracle needs --world (the oracle reads the world's road map)")
        from uavpatrol.policy.oracle import OraclePolicy, TelemetryOraclePolicy, TruthPolicy

        oracle = OraclePolicy(world.roads)
        return TruthPolicy(oracle) if oracle_at == "truth" else TelemetryOraclePolicy(oracle)
    from uavpatrol.models.predictor import Predictor
    from uavpatrol.policy.network import ModelPolicy

    return ModelPolicy(Predictor.load(spec, intra_op_threads=intra_op_threads), edges=edges)
