"""The policy layer: a camera frame (and the drone's telemetry) -> a prediction.

Between the networks (:mod:`uavpatrol.models`) and the controller (:mod:`uavpatrol.control`):
:mod:`~uavpatrol.policy.base` (the one ``Policy`` protocol), :mod:`~uavpatrol.policy.network`
(a network with its post-processing: mirror averaging and the road-edge refinement of
:mod:`~uavpatrol.policy.road_edges`), :mod:`~uavpatrol.policy.oracle` (perception from the
simulator's truth) and :mod:`~uavpatrol.policy.loading` (the one ``load_policy``).
"""
