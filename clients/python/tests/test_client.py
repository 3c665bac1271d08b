"""scoe_client against a real scoe-server, learner and evaluator on loopback.

A quick job made tiny (40 episodes, mu 10): submitted, watched, listed and
fetched through the client, and compared with `scoe run` of the same spec
(same model bytes, same curve). Binaries from $SCOE_BIN_DIR (the build
directory). Bounded: every wait has a deadline, the processes are killed at
the end.
"""

import os
import shutil
import signal
import subprocess
import tempfile
import time
import unittest

import grpc

import scoe_client

BIN = os.environ.get("SCOE_BIN_DIR", "build")

# The tiny job, as overrides of the quick preset.
TINY = dict(episodes=40, ga={"mu": 10, "generations": 3, "tournament": 5},
            eval={"testCount": 50, "snapshotEvery": 20, "hardestCount": 5},
            eval_unit_size=10)
TINY_TEXT = """preset: "quick"
episodes: 40
ga { mu: 10 generations: 3 tournament: 5 }
eval { test_count: 50 snapshot_every: 20 hardest_count: 5 }
eval_unit_size: 10
"""


class ClientTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.dir = tempfile.mkdtemp(prefix="scoe-py-")
        cls.procs = []
        spec = os.path.join(cls.dir, "tiny.textproto")
        with open(spec, "w") as f:
            f.write(TINY_TEXT)
        subprocess.run([os.path.join(BIN, "client/scoe"), "run", "--config",
                        spec, "--seed", "3", "--threads", "1", "--out",
                        os.path.join(cls.dir, "reference")],
                       check=True, timeout=120, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
        port_file = os.path.join(cls.dir, "port")
        cls.tokens = cls.secret("tokens", "admin py-secret\nworker py-worker\n"
                                "viewer py-viewer\n")
        cls.worker_token = cls.secret("worker-token", "py-worker\n")
        cls.viewer_token = cls.secret("viewer-token", "py-viewer\n")
        cls.spawn([os.path.join(BIN, "server/scoe-server"), "--listen",
                   "127.0.0.1:0", "--port-file", port_file, "--data-dir",
                   os.path.join(cls.dir, "data"), "--tokens-file", cls.tokens])
        deadline = time.time() + 20
        while not os.path.exists(port_file) and time.time() < deadline:
            time.sleep(0.02)
        with open(port_file) as f:
            cls.address = "127.0.0.1:" + f.read().strip()
        for role in ("learner", "evaluator"):
            cls.spawn([os.path.join(BIN, "worker/scoe-worker"), "--server",
                       cls.address, "--role", role, "--token-file",
                       cls.worker_token])
        cls.client = scoe_client.Client(cls.address, token="py-secret",
                                        timeout=30)

    @classmethod
    def secret(cls, name, text, mode=0o600):
        path = os.path.join(cls.dir, name)
        with open(path, "w") as f:
            f.write(text)
        os.chmod(path, mode)
        return path

    @classmethod
    def spawn(cls, args):
        path = os.path.join(cls.dir, os.path.basename(args[0]) + ".log")
        with open(path, "ab") as log:
            cls.procs.append(subprocess.Popen(args, stdout=log, stderr=log))

    @classmethod
    def tearDownClass(cls):
        cls.client.close()
        for p in cls.procs:
            p.send_signal(signal.SIGKILL)
            p.wait(timeout=10)
        shutil.rmtree(cls.dir, ignore_errors=True)

    def test_token_roles_and_token_files(self):
        # A viewer token reads but may not submit; a file open to others is
        # refused before any call.
        with scoe_client.Client(self.address, token_file=self.viewer_token,
                                timeout=30) as viewer:
            viewer.list()
            with self.assertRaises(grpc.RpcError) as e:
                viewer.submit(preset="quick", seed=9, **TINY)
            self.assertEqual(e.exception.code(),
                             grpc.StatusCode.PERMISSION_DENIED)
        with scoe_client.Client(self.address, token="wrong") as nobody:
            with self.assertRaises(grpc.RpcError) as e:
                nobody.list()
            self.assertEqual(e.exception.code(),
                             grpc.StatusCode.UNAUTHENTICATED)
        open_file = self.secret("open-token", "py-viewer\n", 0o644)
        with self.assertRaisesRegex(PermissionError, "mode 0644"):
            scoe_client.Client(self.address, token_file=open_file)

    def test_a_job_end_to_end_gives_the_reference_result(self):
        job = self.client.submit(preset="quick", seed=3, **TINY)
        self.assertRegex(job, r"^j[0-9]+$")
        self.assertEqual(self.client.status(job).job_id, job)
        self.assertIn(job, [s.job_id for s in self.client.list()])
        start = time.time()
        statuses = []
        for st in self.client.watch(job):
            statuses.append(st)
            self.assertLess(time.time() - start, 120, "job too slow")
        self.assertGreater(len(statuses), 1)
        self.assertEqual(scoe_client.state_name(statuses[-1]), "succeeded")
        self.assertEqual(statuses[-1].episodes, 40)
        out = os.path.join(self.dir, "results")
        paths = self.client.results(job, out)
        self.assertIn(os.path.join(out, "model.pb"), paths)
        ref = os.path.join(self.dir, "reference")
        with open(os.path.join(out, "model.pb"), "rb") as a, \
                open(os.path.join(ref, "model.pb"), "rb") as b:
            self.assertEqual(a.read(), b.read())
        rows = self.client.curve(job)
        if not isinstance(rows, list):  # a pandas DataFrame
            rows = rows.to_dict("records")
        self.assertEqual([r["episodes"] for r in rows], [0, 20, 40])
        with open(os.path.join(ref, "curve.csv")) as f:
            ref_scores = [line.split(",")[2] for line in f.read().split()[1:]]
        self.assertEqual(["%.3f" % r["mean_score"] for r in rows], ref_scores)

    def test_cancel_and_errors(self):
        job = self.client.submit(spec=TINY_TEXT, seed=4, episodes=10000)
        st = self.client.cancel(job)
        self.assertEqual(scoe_client.state_name(st), "cancelled")
        # A finished watch ends at once with the final status.
        self.assertEqual([scoe_client.state_name(s)
                          for s in self.client.watch(job)], ["cancelled"])
        with self.assertRaises(grpc.RpcError) as e:
            self.client.status("j999")
        self.assertEqual(e.exception.code(), grpc.StatusCode.NOT_FOUND)
        with self.assertRaises(grpc.RpcError) as e:
            self.client.submit(preset="quick", episodes=-5)
        self.assertEqual(e.exception.code(), grpc.StatusCode.INVALID_ARGUMENT)
        self.assertIn("episodes", e.exception.details())
        with self.assertRaises(grpc.RpcError) as e:
            scoe_client.Client(self.address, timeout=10).list()
        self.assertEqual(e.exception.code(), grpc.StatusCode.UNAUTHENTICATED)


if __name__ == "__main__":
    unittest.main()
