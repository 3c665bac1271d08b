"""scoe_client: a Python client of scoe-server (package scoe.v1).

    from scoe_client import Client
    c = Client("127.0.0.1:50051")
    job = c.submit(preset="quick", seed=1)
    for st in c.watch(job):
        print(st.phase, st.episodes)

The gRPC stubs are generated from proto/ by the build (into _gen/, ignored by
git); use the package with PYTHONPATH=clients/python after a build.
"""

import os
import sys

_GEN = os.path.join(os.path.dirname(os.path.abspath(__file__)), "_gen")
if not os.path.isdir(os.path.join(_GEN, "proto")):
    raise ImportError(
        "scoe_client: generated stubs missing in %s; build the project first "
        "(scripts/build.sh)" % _GEN)
# The generated modules import each other as `proto.<name>_pb2`.
if _GEN not in sys.path:
    sys.path.insert(0, _GEN)

from scoe_client.client import Client, read_token_file, state_name  # noqa: E402

__all__ = ["Client", "read_token_file", "state_name"]
