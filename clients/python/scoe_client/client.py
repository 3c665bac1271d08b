"""The Client class: scoe.v1.JobService from Python.

Every call carries a deadline; a token, when given, travels as the metadata
`authorization: Bearer <token>` (an admin token for submit and cancel, a
viewer token is enough for the reads); with `tls_ca` the channel uses TLS. Errors are
grpc.RpcError with the server's status code and message (NOT_FOUND for an
unknown job, INVALID_ARGUMENT naming the offending spec field, ...).
"""

import csv
import io
import os
import stat

import grpc
from google.protobuf import json_format, text_format

from proto import job_pb2, scoe_service_pb2, scoe_service_pb2_grpc

# Both ends allow messages up to 64 MiB (FetchResults ships model + learner).
_MAX_MESSAGE_BYTES = 64 << 20

_STATE_NAMES = {
    scoe_service_pb2.JOB_STATE_RUNNING: "running",
    scoe_service_pb2.JOB_STATE_SUCCEEDED: "succeeded",
    scoe_service_pb2.JOB_STATE_FAILED: "failed",
    scoe_service_pb2.JOB_STATE_CANCELLED: "cancelled",
    scoe_service_pb2.JOB_STATE_QUEUED: "queued",
}

# The states a job does not leave.
_ENDED = (scoe_service_pb2.JOB_STATE_SUCCEEDED,
          scoe_service_pb2.JOB_STATE_FAILED,
          scoe_service_pb2.JOB_STATE_CANCELLED)


def state_name(status):
    """The name of a JobStatus's state: "running", "queued", "succeeded", ..."""
    return _STATE_NAMES.get(status.state, "unknown")


def read_token_file(path):
    """The token in `path`, refused like scoe's own binaries refuse it.

    The file must be a regular file that neither group nor others may read or
    write (mode 0600 or 0400), owned by this process's user (root may read
    any owner's); surrounding whitespace is dropped. Raises PermissionError
    naming the mode or owner it has and what is needed, ValueError for an
    empty file or a token with characters outside 0x21..0x7e.
    """
    fd = os.open(path, os.O_RDONLY | os.O_CLOEXEC)
    try:
        st = os.fstat(fd)
        me = os.geteuid()
        if not stat.S_ISREG(st.st_mode):
            raise PermissionError(f"secret file {path} is not a regular file")
        if st.st_mode & 0o077:
            raise PermissionError(
                f"secret file {path} has mode {stat.S_IMODE(st.st_mode):04o}, "
                f"open to group or others; it must be readable by its owner "
                f"only: mode 0600 or 0400 (chmod 600 {path}), owned by uid "
                f"{me} (the user this process runs as)")
        if st.st_uid != me and me != 0:
            raise PermissionError(
                f"secret file {path} is owned by uid {st.st_uid}, not by uid "
                f"{me} (the user this process runs as)")
        data = b""
        while True:
            chunk = os.read(fd, 4096)
            if not chunk:
                break
            data += chunk
    finally:
        os.close(fd)
    token = data.decode("latin-1").strip()
    if not token:
        raise ValueError(f"token file {path} holds no token (it is empty)")
    if any(not 0x21 <= ord(c) <= 0x7E for c in token):
        raise ValueError(f"token file {path}: a token is printable ASCII "
                         "without spaces (0x21..0x7e)")
    return token


def _nest(overrides):
    """{"ga__mu": 10, "episodes": 40} -> {"ga": {"mu": 10}, "episodes": 40}."""
    out = {}
    for key, value in overrides.items():
        parts = key.split("__")
        node = out
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        if isinstance(value, dict) and isinstance(node.get(parts[-1]), dict):
            node[parts[-1]].update(value)
        else:
            node[parts[-1]] = value
    return out


def _number(text):
    try:
        return int(text)
    except ValueError:
        try:
            return float(text)
        except ValueError:
            return text


class Client:
    """A connection to scoe-server's JobService.

    address: "host:port" of the server.
    token: the bearer token the server requires (an admin token, or a viewer
      token for reads only).
    token_file: read the token from this file instead (read_token_file: mode
      0600 or 0400, this user's own).
    Without either, the token comes from $SCOE_TOKEN_FILE, else $SCOE_TOKEN,
    else none is sent.
    tls_ca: path of the PEM CA that signed the server's certificate (None:
      plaintext).
    timeout: deadline of every unary call, in seconds.
    """

    def __init__(self, address="127.0.0.1:50051", token=None, tls_ca=None,
                 timeout=60.0, token_file=None):
        if token and token_file:
            raise ValueError("give token or token_file, not both")
        if not token:
            token_file = token_file or os.environ.get("SCOE_TOKEN_FILE")
            token = (read_token_file(token_file) if token_file
                     else os.environ.get("SCOE_TOKEN"))
        options = [("grpc.max_receive_message_length", _MAX_MESSAGE_BYTES),
                   ("grpc.max_send_message_length", _MAX_MESSAGE_BYTES)]
        if tls_ca:
            with open(tls_ca, "rb") as f:
                creds = grpc.ssl_channel_credentials(root_certificates=f.read())
            self._channel = grpc.secure_channel(address, creds, options)
        else:
            self._channel = grpc.insecure_channel(address, options)
        self._stub = scoe_service_pb2_grpc.JobServiceStub(self._channel)
        self._metadata = (("authorization", "Bearer " + token),) if token else ()
        self._timeout = timeout

    def close(self):
        self._channel.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def _call(self, method, request, timeout=None):
        return method(request, timeout=timeout or self._timeout,
                      metadata=self._metadata)

    def submit(self, preset=None, spec=None, mode=None, seed=None,
               **overrides):
        """Submits a job; returns its id (e.g. "j3").

        preset: "quick", "standard" or "paper" (the server resolves it).
        spec: a scoe.JobSpec message, a dict of its fields (JSON names) or its
          text format, as a base.
        mode: "scoe" or "random". seed: the job's seed.
        overrides: further JobSpec fields, e.g. episodes=40,
          ga={"mu": 10} or ga__mu=10 (double underscore: a nested field).
        """
        msg = job_pb2.JobSpec()
        if isinstance(spec, job_pb2.JobSpec):
            msg.CopyFrom(spec)
        elif isinstance(spec, dict):
            json_format.ParseDict(spec, msg)
        elif isinstance(spec, str):
            text_format.Parse(spec, msg)
        elif spec is not None:
            raise TypeError("spec: a JobSpec, a dict or text, got %r" % spec)
        if overrides:
            json_format.ParseDict(_nest(overrides), msg)
        if preset is not None:
            msg.preset = preset
        if mode is not None:
            msg.mode = mode
        if seed is not None:
            msg.seed = seed
        resp = self._call(self._stub.Submit,
                          scoe_service_pb2.SubmitRequest(spec=msg))
        return resp.job_id

    def status(self, job_id):
        """The job's JobStatus (proto/scoe_service.proto)."""
        return self._call(self._stub.Get,
                          scoe_service_pb2.GetJobRequest(job_id=job_id))

    def list(self):
        """Every job the server knows, oldest first (JobStatus messages)."""
        return list(self._call(self._stub.List,
                               scoe_service_pb2.ListRequest()).jobs)

    def cancel(self, job_id):
        """Stops a running job; returns its status."""
        return self._call(self._stub.Cancel,
                          scoe_service_pb2.CancelRequest(job_id=job_id))

    def watch(self, job_id, stream_timeout=60.0):
        """Yields the job's statuses as it moves on, the last one when it ends.

        Each Watch stream has a deadline of `stream_timeout` seconds; the
        watch reconnects after it (or after the server went away briefly).
        """
        while True:
            last = None
            try:
                for st in self._stub.Watch(
                        scoe_service_pb2.WatchRequest(job_id=job_id),
                        timeout=stream_timeout, metadata=self._metadata):
                    last = st
                    yield st
                    if st.state in _ENDED:
                        return
            except grpc.RpcError as e:
                if e.code() not in (grpc.StatusCode.DEADLINE_EXCEEDED,
                                    grpc.StatusCode.UNAVAILABLE):
                    raise
            if last is not None and last.state in _ENDED:
                return

    def _files(self, job_id):
        resp = self._call(self._stub.FetchResults,
                          scoe_service_pb2.FetchResultsRequest(job_id=job_id))
        return {f.name: f.content for f in resp.files}

    def results(self, job_id, out_dir):
        """Writes the finished job's results directory (the files `scoe run
        --out` writes) into out_dir; returns the paths written."""
        os.makedirs(out_dir, exist_ok=True)
        paths = []
        for name, content in sorted(self._files(job_id).items()):
            path = os.path.join(out_dir, os.path.basename(name))
            with open(path, "wb") as f:
                f.write(content)
            paths.append(path)
        return paths

    def curve(self, job_id):
        """The finished job's test curve (curve.csv): one row per snapshot
        with episodes, train_seconds, mean_score, success_rate, mean_gap,
        model_version, distinct and mean_distance (the population's
        diversity; 0 in random mode). A pandas DataFrame when pandas is
        installed, else a list of dicts."""
        text = self._files(job_id)["curve.csv"].decode()
        rows = [{k: _number(v) for k, v in row.items()}
                for row in csv.DictReader(io.StringIO(text))]
        try:
            import pandas
        except ImportError:
            return rows
        return pandas.DataFrame(rows)
