"""Stubs generated at build time (setup.py) from the repository's proto/:
view_optimiser_pb2(_grpc) for vopt.v1, and health_pb2(_grpc) for
grpc.health.v1 (used only when grpcio's own grpc_health is not installed).
Their imports point into this package, so nothing lands at top level."""
