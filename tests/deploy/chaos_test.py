#!/usr/bin/python3
"""The chaos test (ctest label `chaos`): a seeded schedule of faults against a
real fleet in network namespaces, and not one result lost.

scoe-server runs in one network namespace, two learners and three evaluators
in one namespace each, joined to the server's by veth pairs; the test itself
reaches the server over one more veth pair (its gRPC port and /metrics).
Eight small jobs and a 2x2 sweep run on the fleet while a schedule drawn from
one seeded RNG injects faults of nine kinds (docs/testing.md, "The chaos
test"):

  kill-server       SIGKILL scoe-server, restart it on its data directory
  crash-at-write    SIGKILL it and restart it with SCOE_TEST_CRASH_AT_WRITE=N
                    (common/base/file_io.cc): it kills itself in the middle
                    of its Nth file write or result log append; then restart
                    it plainly
  kill-learner      SIGKILL a learner, start a new one
  kill-evaluator    SIGKILL an evaluator, start a new one
  stop-worker       SIGSTOP a worker for longer than the lease, then SIGCONT
  cut-link          a worker's link down for 0.5 s to lease + 2 s, then up
  duplicate         SIGUSR1 to a worker (--test-resend-completions): its next
                    accepted completion is sent again at once
  late              SIGUSR2: its next accepted completion is sent again two
                    lease periods later
  wrong-numerics    an evaluator registering another numerics fingerprint
                    (--numerics-fingerprint-override) runs for a few seconds;
                    it must get no unit and the server must count the refusals

Every job must then succeed and its results equal those of `scoe run
--config` of its spec (run beside the chaos) byte for byte: every file of
the results directory, curve.csv without its wall-time column and
summary.txt without its *_seconds lines (normalized()). A job that differs, is missing
or did not succeed counts as results lost; one whose work counters alone
differ (evaluations, cache_hits, loop_cuts: work done twice after a restart)
fails the test too; the test prints the faults per
kind, the server's counters (summed over its incarnations) and
"results lost: 0", and fails on any loss, a job not done in time, a wrong-
numerics worker that got work, or fewer than 50 faults injected while jobs
ran. Every wait and every request loop is bounded; the namespaces, processes
and the scratch directory go on any exit. Exit 77 (SKIPPED) without root or
iproute2.

  usage: chaos_test.py BUILD_DIR [--seed N] [--faults N] [--keep]
"""

import argparse
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

SKIP = 77
LEASE_SECONDS = 2.0
# The whole test, from the first namespace to the last comparison.
DEADLINE_SECONDS = 780
GRPC_PORT = 50051
METRICS_PORT = 9464

# A job of about 4 s of CPU: the integration tests' tiny job with twice the
# episodes, so that each runs through several phases and checkpoints.
JOB_SPEC = """preset: "quick"
episodes: 80
ga { mu: 10 generations: 3 tournament: 5 }
eval { test_count: 50 snapshot_every: 20 hardest_count: 5 }
eval_unit_size: 10
"""
JOBS = [("scoe" if i % 2 else "random", i) for i in range(1, 9)]
SWEEP_SPEC = ("name: \"chaos\"\nbase {\n" + JOB_SPEC + "}\n"
              "axes { field: \"mode\" values: [\"scoe\", \"random\"] }\n"
              "axes { field: \"seed\" range { from: 21 to: 22 } }\n")

# How many faults of each kind a schedule holds (60 in all); their order,
# targets, gaps and durations come from the seeded RNG.
KINDS = {
    "kill-server": 6,
    "crash-at-write": 4,
    "kill-learner": 6,
    "kill-evaluator": 8,
    "stop-worker": 8,
    "cut-link": 8,
    "duplicate": 8,
    "late": 6,
    "wrong-numerics": 6,
}
MIN_FAULTS = 50
MIN_KINDS = 6
LEARNERS = ["l1", "l2"]
EVALUATORS = ["e1", "e2", "e3"]
ROGUE = "bad"  # the wrong-numerics evaluator's namespace


def log(msg):
    print(f"[{time.strftime('%H:%M:%S')} chaos] {msg}", file=sys.stderr,
          flush=True)


class Failure(Exception):
    pass


def run(cmd, timeout=30, check=True, **kw):
    """Runs cmd (bounded); its stdout. Failure naming it if check fails."""
    try:
        p = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True, timeout=timeout, **kw)
    except subprocess.TimeoutExpired:
        raise Failure(f"timed out after {timeout}s: {' '.join(cmd)}")
    if check and p.returncode != 0:
        raise Failure(f"exit {p.returncode} from {' '.join(cmd)}: "
                      f"{p.stderr.strip()[-400:]}")
    return p.stdout


class Chaos:
    def __init__(self, args):
        self.bin = os.path.abspath(args.build_dir)
        self.seed = args.seed
        self.rng = random.Random(args.seed)
        self.keep = args.keep
        self.n_faults = args.faults
        self.t0 = time.monotonic()
        tag = f"{os.getpid() % 65536:04x}"
        self.tag = tag
        # Addresses: the test's link 10.<net>.0.1 (here) / .0.2 (server);
        # worker k at 10.<net>.k.2 behind 10.<net>.k.1.
        self.net = 218 + os.getpid() % 8
        self.srv_ns = f"scoe-csrv-{tag}"
        self.hosts = LEARNERS + EVALUATORS + [ROGUE]
        self.work = tempfile.mkdtemp(prefix="scoe-chaos-")
        self.namespaces = []
        self.links = []  # root-side control veth
        self.procs = {}  # name -> Popen (server, workers, rogue)
        self.started = {}  # name -> monotonic start time
        self.refs = []  # reference processes
        self.pending = []  # (due, description, undo)
        self.ref_queue = []  # (name, scoe run arguments) not started yet
        self.stopped = set()
        self.down = set()
        self.server_gen = 0
        self.metrics_last = {}  # server incarnation -> last scrape
        self.faults = []  # (seconds, kind, target, detail)
        self.faults_while_running = 0
        self.total_jobs = len(JOBS) + 4
        self.jobs_done = False
        # Jobs whose summary.txt work counters differ from `scoe run`'s.
        self.work_redone = []

    # ------------------------------------------------------------- plumbing

    def elapsed(self):
        return time.monotonic() - self.t0

    def check_deadline(self, what):
        if self.elapsed() > DEADLINE_SECONDS:
            raise Failure(f"over the {DEADLINE_SECONDS}s bound while {what}")

    def ns(self, host):
        return f"scoe-c{host}-{self.tag}"

    def host_index(self, host):
        return self.hosts.index(host) + 1

    def server_addr(self):
        return f"10.{self.net}.0.2:{GRPC_PORT}"

    def setup_network(self):
        def ip(*a):
            run(["ip", *a])
        try:
            ip("netns", "add", self.srv_ns)
        except Failure as e:
            print(f"SKIPPED: cannot create network namespaces here: {e}",
                  file=sys.stderr)
            sys.exit(SKIP)
        self.namespaces.append(self.srv_ns)
        ip("-n", self.srv_ns, "link", "set", "lo", "up")
        # The test's own link (never cut).
        here, there = f"cc{self.tag}", f"cs{self.tag}"
        ip("link", "add", here, "type", "veth", "peer", "name", there,
           "netns", self.srv_ns)
        self.links.append(here)
        ip("addr", "add", f"10.{self.net}.0.1/24", "dev", here)
        ip("-n", self.srv_ns, "addr", "add", f"10.{self.net}.0.2/24", "dev",
           there)
        ip("link", "set", here, "up")
        ip("-n", self.srv_ns, "link", "set", there, "up")
        for h in self.hosts:
            k = self.host_index(h)
            ns = self.ns(h)
            ip("netns", "add", ns)
            self.namespaces.append(ns)
            ip("-n", ns, "link", "set", "lo", "up")
            ip("link", "add", self.srv_if(h), "netns", self.srv_ns, "type",
               "veth", "peer", "name", f"ch{self.tag}{k}", "netns", ns)
            ip("-n", self.srv_ns, "addr", "add", f"10.{self.net}.{k}.1/24",
               "dev", self.srv_if(h))
            ip("-n", ns, "addr", "add", f"10.{self.net}.{k}.2/24", "dev",
               f"ch{self.tag}{k}")
            ip("-n", self.srv_ns, "link", "set", self.srv_if(h), "up")
            ip("-n", ns, "link", "set", f"ch{self.tag}{k}", "up")

    def srv_if(self, host):
        return f"cv{self.tag}{self.host_index(host)}"

    def cleanup(self):
        for name, p in list(self.procs.items()):
            if p.poll() is None:
                try:
                    p.send_signal(signal.SIGKILL)
                except ProcessLookupError:
                    pass
        for p in list(self.procs.values()) + self.refs:
            if p.poll() is None:
                try:
                    p.kill()
                except ProcessLookupError:
                    pass
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        for link in self.links:
            subprocess.run(["ip", "link", "del", link], stderr=subprocess.DEVNULL,
                           timeout=10)
        for ns in reversed(self.namespaces):
            subprocess.run(["ip", "netns", "del", ns], stderr=subprocess.DEVNULL,
                           timeout=10)

    # ------------------------------------------------------------ processes

    def logfile(self, name):
        return open(os.path.join(self.work, f"{name}.log"), "a")

    def start_server(self, crash_at=0):
        env = dict(os.environ)
        env.pop("SCOE_TEST_CRASH_AT_WRITE", None)
        if crash_at:
            env["SCOE_TEST_CRASH_AT_WRITE"] = str(crash_at)
        self.server_gen += 1
        with self.logfile("server") as f:
            f.write(f"=== chaos: server incarnation {self.server_gen}"
                    f"{f' armed to crash at write {crash_at}' if crash_at else ''}\n")
            f.flush()
            p = subprocess.Popen(
                ["ip", "netns", "exec", self.srv_ns,
                 f"{self.bin}/server/scoe-server",
                 "--listen", f"0.0.0.0:{GRPC_PORT}",
                 "--data-dir", os.path.join(self.work, "data"),
                 "--lease-seconds", str(LEASE_SECONDS),
                 "--metrics-listen", f"0.0.0.0:{METRICS_PORT}"],
                stdout=f, stderr=f, env=env)
        self.procs["server"] = p
        self.started["server"] = time.monotonic()

    def start_worker(self, host, rogue=False):
        role = "learner" if host in LEARNERS else "evaluator"
        k = self.host_index(host)
        cmd = ["ip", "netns", "exec", self.ns(host),
               f"{self.bin}/worker/scoe-worker",
               "--server", f"10.{self.net}.{k}.1:{GRPC_PORT}",
               "--role", role, "--name", host]
        if role == "learner":
            cmd += ["--train-threads", "1"]
        if rogue:
            cmd += ["--numerics-fingerprint-override", "chaos-wrong-numerics"]
        else:
            cmd += ["--test-resend-completions"]
        with self.logfile(host) as f:
            self.procs[host] = subprocess.Popen(cmd, stdout=f, stderr=f)
        self.started[host] = time.monotonic()

    def kill(self, name):
        p = self.procs[name]
        if p.poll() is None:
            p.send_signal(signal.SIGKILL)
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            raise Failure(f"{name} did not die of SIGKILL within 10 s")
        self.stopped.discard(name)

    def cli(self, *args, timeout=60):
        return run([f"{self.bin}/client/scoe", *args, "--server",
                    self.server_addr()], timeout=timeout)

    # -------------------------------------------------------------- metrics

    def scrape(self):
        """The server's counters now (name -> summed value), or None."""
        url = f"http://10.{self.net}.0.2:{METRICS_PORT}/metrics"
        try:
            with urllib.request.urlopen(url, timeout=2) as r:
                text = r.read().decode()
        except OSError:
            return None
        sums = {}
        states = {}
        for line in text.splitlines():
            if not line or line.startswith("#"):
                continue
            m = re.match(r'^([a-z_]+)(\{[^}]*\})? ([-+0-9.eE]+|NaN)$', line)
            if not m:
                continue
            name, labels, value = m.group(1), m.group(2) or "", m.group(3)
            v = float(value)
            sums[name] = sums.get(name, 0.0) + v
            if name == "scoe_jobs":
                st = re.search(r'state="([a-z]+)"', labels)
                if st:
                    states[st.group(1)] = v
        sums["jobs_by_state"] = states
        self.metrics_last[self.server_gen] = sums
        return sums

    def counter(self, name):
        return int(sum(m.get(name, 0) for m in self.metrics_last.values()))

    def jobs_state(self):
        m = self.metrics_last.get(self.server_gen)
        return m["jobs_by_state"] if m else {}

    # ------------------------------------------------------ waiting, events

    def service(self):
        """Undoes the faults that are due, restarts workers that died by
        themselves, notices whether the jobs are done."""
        now = time.monotonic()
        due = [e for e in self.pending if e[0] <= now]
        self.pending = [e for e in self.pending if e[0] > now]
        for _, what, undo in due:
            undo()
            log(f"  undo: {what}")
        self.pump_references()
        self.scrape()
        st = self.jobs_state()
        if st.get("failed", 0) or st.get("cancelled", 0):
            raise Failure(f"a job failed or was cancelled: {st}")
        if st.get("succeeded", 0) == self.total_jobs:
            self.jobs_done = True

    def pause(self, seconds):
        end = time.monotonic() + seconds
        while True:
            self.service()
            left = end - time.monotonic()
            if left <= 0:
                return
            time.sleep(min(0.25, left))

    def wait_until(self, what, cond, limit):
        end = time.monotonic() + limit
        while not cond():
            self.check_deadline(what)
            if time.monotonic() > end:
                raise Failure(f"timed out after {limit}s waiting for {what}")
            self.service()
            time.sleep(0.2)

    # ---------------------------------------------------------- the faults

    def record(self, kind, target, detail=""):
        t = self.elapsed()
        if not self.jobs_done:
            self.faults_while_running += 1
        self.faults.append((t, kind, target, detail))
        log(f"fault {len(self.faults):2d} at {t:6.1f}s: {kind} {target} "
            f"{detail}".rstrip())

    def live_workers(self, pool):
        return [h for h in pool
                if self.procs[h].poll() is None
                and time.monotonic() - self.started[h] > 1.0]

    def let_stops_expire(self):
        """Waits (at most 5 s) until every SIGSTOPped worker is continued: a
        lease expires only in the server that issued it, so killing the
        server while a worker is stopped would hide the expiry the stop is
        there to cause."""
        end = time.monotonic() + 5
        while self.stopped and time.monotonic() < end:
            self.pause(0.1)

    def fault(self, kind):
        r = self.rng
        if kind == "kill-server":
            self.let_stops_expire()
            self.scrape()
            self.kill("server")
            delay = r.uniform(0.0, 1.0)
            self.record(kind, "scoe-server", f"(restart in {delay:.1f}s)")
            self.pause(delay)
            self.start_server()
        elif kind == "crash-at-write":
            # At start the server rewrites each running job's meta (about 10
            # writes), then appends each batch of accepted results to its
            # job's result log (one write per batch; the hook counts appends
            # too, leaving a torn log tail) and checkpoints every few
            # seconds (3 writes each): N up to 30 crashes it in any of them.
            n = r.randint(1, 30)
            self.let_stops_expire()
            self.scrape()
            self.kill("server")
            self.start_server(crash_at=n)
            p = self.procs["server"]
            end = time.monotonic() + 60
            while p.poll() is None:
                self.check_deadline("waiting for the armed server to crash")
                if time.monotonic() > end:
                    raise Failure(f"the server armed to crash at write {n} "
                                  "was still running after 60 s")
                if self.jobs_done:
                    break  # nothing left to write
                self.pause(0.1)
            if p.poll() is None:
                log(f"crash-at-write {n}: the jobs are done, nothing is "
                    "written; the armed server is killed instead")
                self.kill("server")
            else:
                with open(os.path.join(self.work, "server.log")) as f:
                    hooked = f"SCOE_TEST_CRASH_AT_WRITE={n}: killed" in f.read()
                if not hooked or p.returncode != -signal.SIGKILL:
                    raise Failure(f"the armed server exited ({p.returncode}) "
                                  "without the crash hook's line")
                self.record(kind, "scoe-server", f"(killed in write {n})")
            self.start_server()
        elif kind in ("kill-learner", "kill-evaluator"):
            pool = LEARNERS if kind == "kill-learner" else EVALUATORS
            h = r.choice(pool)
            self.kill(h)
            self.record(kind, h)
            self.start_worker(h)
        elif kind == "stop-worker":
            # Mostly a learner: it holds its training unit's lease all the
            # time it trains, where an evaluator is often between units.
            h = r.choice(LEARNERS) if r.random() < 0.75 else r.choice(EVALUATORS)
            hold = LEASE_SECONDS + r.uniform(0.5, 1.5)
            if h in self.stopped or self.procs[h].poll() is not None:
                h = next((x for x in LEARNERS + EVALUATORS
                          if x not in self.stopped
                          and self.procs[x].poll() is None), None)
                if h is None:
                    log("stop-worker: every worker is stopped; skipped")
                    return
            p = self.procs[h]
            p.send_signal(signal.SIGSTOP)
            self.stopped.add(h)
            self.record(kind, h, f"for {hold:.1f}s")

            def cont(h=h, p=p):
                if p.poll() is None:
                    p.send_signal(signal.SIGCONT)
                self.stopped.discard(h)
            self.pending.append((time.monotonic() + hold, f"SIGCONT {h}", cont))
        elif kind == "cut-link":
            h = r.choice(LEARNERS + EVALUATORS)
            hold = r.uniform(0.5, LEASE_SECONDS + 2)
            if h in self.down:
                h = next((x for x in LEARNERS + EVALUATORS
                          if x not in self.down), None)
                if h is None:
                    log("cut-link: every link is down; skipped")
                    return
            run(["ip", "-n", self.srv_ns, "link", "set", self.srv_if(h), "down"])
            self.down.add(h)
            self.record(kind, h, f"for {hold:.1f}s")

            def up(h=h):
                run(["ip", "-n", self.srv_ns, "link", "set", self.srv_if(h),
                     "up"])
                self.down.discard(h)
            self.pending.append((time.monotonic() + hold, f"link of {h} up", up))
        elif kind in ("duplicate", "late"):
            live = self.live_workers(LEARNERS + EVALUATORS)
            h = r.choice(LEARNERS + EVALUATORS)
            if h not in live:
                if not live:
                    log(f"{kind}: no worker has been up for 1 s; skipped")
                    return
                h = live[0]
            self.procs[h].send_signal(
                signal.SIGUSR1 if kind == "duplicate" else signal.SIGUSR2)
            self.record(kind, h)
        elif kind == "wrong-numerics":
            hold = r.uniform(3.0, 6.0)
            if ROGUE in self.procs and self.procs[ROGUE].poll() is None:
                self.stop_rogue()
            self.start_worker(ROGUE, rogue=True)
            self.record(kind, ROGUE, f"for {hold:.1f}s")
            self.pending.append((time.monotonic() + hold,
                                 "wrong-numerics worker stopped",
                                 self.stop_rogue))
        else:
            raise Failure(f"unknown fault kind {kind}")

    def stop_rogue(self):
        p = self.procs[ROGUE]
        if p.poll() is None:
            p.send_signal(signal.SIGTERM)
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)

    # ---------------------------------------------------------------- flow

    def write(self, name, text):
        path = os.path.join(self.work, name)
        with open(path, "w") as f:
            f.write(text)
        return path

    def start_references(self, spec, sweep_specs):
        """`scoe run --config` of every job, two at a time, beside the
        chaos."""
        cmds = []
        for mode, seed in JOBS:
            cmds.append((f"job-{mode}-{seed}",
                         ["--config", spec, "--mode", mode, "--seed", str(seed)]))
        for label in sorted(os.listdir(sweep_specs)):
            cmds.append((label[:-len(".textproto")],
                         ["--config", os.path.join(sweep_specs, label)]))
        self.ref_queue = cmds
        os.makedirs(os.path.join(self.work, "ref"))

    def pump_references(self):
        running = [p for p in self.refs if p.poll() is None]
        for p in self.refs:
            if p.poll() not in (None, 0):
                raise Failure(f"a reference run failed: {' '.join(p.args)}")
        while len(running) < 2 and self.ref_queue:
            name, args = self.ref_queue.pop(0)
            with self.logfile(f"ref-{name}") as f:
                p = subprocess.Popen(
                    [f"{self.bin}/client/scoe", "run",
                     *args, "--threads", "1", "--out",
                     os.path.join(self.work, "ref", name)],
                    stdout=f, stderr=f)
            self.refs.append(p)
            running.append(p)

    def main(self):
        self.setup_network()
        log(f"seed {self.seed} (replay: chaos_test.py BUILD_DIR --seed "
            f"{self.seed}); scratch {self.work}; lease {LEASE_SECONDS}s")
        spec = self.write("job.textproto", JOB_SPEC)
        sweep = self.write("sweep.textproto", SWEEP_SPEC)
        specs = os.path.join(self.work, "sweep-specs")
        run([f"{self.bin}/client/scoe", "sweep", "show", sweep, "--specs",
             specs])
        self.start_references(spec, specs)
        self.pump_references()

        self.start_server()
        self.wait_until("scoe-server", lambda: self.scrape() is not None, 30)
        for h in LEARNERS + EVALUATORS:
            self.start_worker(h)
        sweep_out = self.cli("sweep", "submit", sweep).strip().splitlines()
        sweep_id = sweep_out[-1].split()[0] if sweep_out else ""
        if not re.match(r"^s[0-9a-f]{16}$", sweep_id):
            raise Failure(f"no sweep id in: {sweep_out}")
        jobs = {}
        for mode, seed in JOBS:
            out = self.cli("submit", "--config", spec, "--mode", mode,
                           "--seed", str(seed)).strip().splitlines()
            jobs[f"job-{mode}-{seed}"] = out[-1]
        log(f"submitted {', '.join(jobs.values())} and sweep {sweep_id}")

        # The schedule: a shuffled multiset of kinds, seeded gaps.
        schedule = [k for k, n in KINDS.items() for _ in range(n)]
        self.rng.shuffle(schedule)
        schedule = schedule[:self.n_faults]
        log(f"schedule of {len(schedule)} faults: " + ", ".join(
            f"{k} x{schedule.count(k)}" for k in KINDS if k in schedule))
        self.pause(2.0)
        for kind in schedule:
            self.check_deadline("injecting faults")
            self.pump_references()
            self.fault(kind)
            self.pause(self.rng.uniform(0.2, 1.0))
        # Undo what is still pending, now.
        for _, what, undo in self.pending:
            undo()
            log(f"  undo: {what}")
        self.pending = []
        if self.procs["server"].poll() is not None:
            raise Failure("scoe-server is not running after the schedule")
        log(f"schedule done at {self.elapsed():.1f}s; waiting for the jobs")

        def all_done():
            self.pump_references()
            return self.jobs_done
        self.wait_until("every job to succeed", all_done,
                        DEADLINE_SECONDS - self.elapsed())
        log(f"all {self.total_jobs} jobs succeeded at {self.elapsed():.1f}s")
        self.scrape()

        # The results, fetched over the test's link.
        out = os.path.join(self.work, "out")
        for name, job in jobs.items():
            self.cli("results", job, "--out", os.path.join(out, name))
        self.cli("sweep", "results", sweep_id, "--out",
                 os.path.join(out, "sweep"), timeout=120)
        for label in os.listdir(os.path.join(out, "sweep")):
            d = os.path.join(out, "sweep", label)
            if os.path.isdir(d):
                os.rename(d, os.path.join(out, label))
        self.wait_until("the reference runs",
                        lambda: (self.pump_references() or True) and
                        not self.ref_queue and
                        all(p.poll() is not None for p in self.refs),
                        DEADLINE_SECONDS - self.elapsed())
        self.pump_references()  # fails on a failed reference
        lost = self.compare(os.path.join(self.work, "ref"), out)
        self.stop_workers()
        self.report(lost)
        return 0 if not self.failures else 1

    def stop_workers(self):
        for h in LEARNERS + EVALUATORS:
            p = self.procs[h]
            if p.poll() is None:
                p.send_signal(signal.SIGTERM)
        for h in LEARNERS + EVALUATORS:
            try:
                self.procs[h].wait(timeout=20)
            except subprocess.TimeoutExpired:
                self.procs[h].kill()

    def compare(self, ref_root, out_root):
        """The jobs whose results are not exactly the reference's."""
        lost = []
        for name in sorted(os.listdir(ref_root)):
            ref, got = os.path.join(ref_root, name), os.path.join(out_root, name)
            bad = []
            files = sorted(os.listdir(ref))
            if not os.path.isdir(got):
                bad.append("no results")
            else:
                for f in files:
                    a, b = os.path.join(ref, f), os.path.join(got, f)
                    if not os.path.exists(b):
                        bad.append(f"{f} missing")
                    elif normalized(a, False) != normalized(b, False):
                        bad.append(f"{f} differs")
                    elif normalized(a) != normalized(b):
                        self.work_redone.append(name)
                        log(f"WORK REDONE {name}: summary.txt's work counters "
                            f"differ from `scoe run`'s")
            if bad:
                lost.append(name)
                log(f"LOST {name}: {', '.join(bad)}")
            else:
                log(f"{name}: {len(files)} files equal `scoe run`")
        if len(os.listdir(ref_root)) != self.total_jobs:
            raise Failure(f"{len(os.listdir(ref_root))} references for "
                          f"{self.total_jobs} jobs")
        return lost

    def report(self, lost):
        self.failures = []
        by_kind = {k: 0 for k in KINDS}
        for _, kind, _, _ in self.faults:
            by_kind[kind] += 1
        resent = {"ignored as a duplicate": 0, "ACCEPTED": 0, "refused": 0}
        rogue_units = None
        for h in LEARNERS + EVALUATORS + [ROGUE]:
            path = os.path.join(self.work, f"{h}.log")
            if not os.path.exists(path):
                continue
            with open(path, errors="replace") as f:
                text = f.read()
            for m in re.finditer(r"test hook: resent job \S+ unit \d+ "
                                 r"\([a-z ]+\): (ignored as a duplicate|"
                                 r"ACCEPTED|refused)", text):
                resent[m.group(1)] += 1
            if h == ROGUE:
                runs = [int(x) for x in
                        re.findall(r"stopping after (\d+) units", text)]
                rogue_units = sum(runs) + len(
                    re.findall(r"job \S+ unit \d+ not run", text))
        print(f"chaos seed {self.seed}: {len(self.faults)} faults in "
              f"{len(set(k for _, k, _, _ in self.faults))} kinds "
              f"({self.faults_while_running} while jobs ran), "
              f"{self.elapsed():.0f}s wall")
        for k, n in by_kind.items():
            print(f"  faults {k:15s} {n}")
        print(f"  server incarnations     {self.server_gen}")
        print(f"  units leased            {self.counter('scoe_leases_issued_total')}")
        print(f"  units completed         {self.counter('scoe_units_completed_total')}")
        print(f"  leases expired          {self.counter('scoe_leases_expired_total')}")
        print(f"  refused as duplicate    {self.counter('scoe_duplicate_completions_total')}")
        print(f"  refused as unknown unit {self.counter('scoe_unknown_unit_completions_total')}")
        print(f"  refused as invalid      {self.counter('scoe_rejected_results_total')}")
        print(f"  numerics refusals       {self.counter('scoe_numerics_refusals_total')}")
        print(f"  resent completions      " + ", ".join(
            f"{v} {k}" for k, v in resent.items()))
        print(f"  units run by the wrong-numerics worker {rogue_units}")
        print(f"  jobs with work redone   {len(self.work_redone)} "
              f"(summary.txt's work counters differ)")
        print(f"results lost: {len(lost)}")
        if lost:
            self.failures.append(f"results lost in {', '.join(lost)}")
        if self.work_redone:
            self.failures.append(f"work redone in {', '.join(self.work_redone)}")
        if self.faults_while_running < MIN_FAULTS:
            self.failures.append(f"only {self.faults_while_running} faults "
                                 f"while jobs ran (at least {MIN_FAULTS})")
        if len(set(k for _, k, _, _ in self.faults)) < MIN_KINDS:
            self.failures.append(f"fewer than {MIN_KINDS} kinds of fault")
        if by_kind["wrong-numerics"] and (
                rogue_units != 0 or
                self.counter("scoe_numerics_refusals_total") == 0):
            self.failures.append("the wrong-numerics worker got work or was "
                                 "not refused")
        if by_kind["stop-worker"] + by_kind["cut-link"] and \
                self.counter("scoe_leases_expired_total") == 0:
            self.failures.append("no lease expired")
        for f in self.failures:
            log(f"FAIL: {f}")


def normalized(path, counters=True):
    """The file's bytes, without what depends on the wall clock: curve.csv's
    second column (train_seconds) and summary.txt's *_seconds lines; with
    counters=False also without summary.txt's work counters (evaluations,
    cache_hits, loop_cuts), which tell how much work was done rather than
    what came of it (the checkpoint keeps the fitness cache, so a restarted
    server must not evaluate anything again)."""
    with open(path, "rb") as f:
        data = f.read()
    name = os.path.basename(path)
    if name == "curve.csv":
        return b"\n".join(b",".join(l.split(b",")[:1] + l.split(b",")[2:])
                          for l in data.split(b"\n"))
    if name == "summary.txt":
        return b"\n".join(
            l for l in data.split(b"\n")
            if not re.match(rb"^\w+_seconds " if counters else
                            rb"^(\w+_seconds|evaluations|cache_hits|"
                            rb"loop_cuts) ", l))
    return data


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("build_dir")
    ap.add_argument("--seed", type=int, default=None,
                    help="schedule seed (default: from the clock, printed)")
    ap.add_argument("--faults", type=int, default=sum(KINDS.values()),
                    help="faults to inject (default all of the schedule)")
    ap.add_argument("--keep", action="store_true",
                    help="keep the scratch directory (logs, data directory)")
    args = ap.parse_args()
    if args.seed is None:
        args.seed = int(time.time() * 1000) % 1000000
    if not 1 <= args.faults <= sum(KINDS.values()):
        ap.error(f"--faults {args.faults} is out of range (1 to "
                 f"{sum(KINDS.values())})")
    if os.geteuid() != 0:
        print("SKIPPED: needs root for ip netns", file=sys.stderr)
        return SKIP
    if shutil.which("ip") is None:
        print("SKIPPED: iproute2 (ip) is not installed", file=sys.stderr)
        return SKIP
    chaos = Chaos(args)
    chaos.failures = []
    code = 1
    for sig in (signal.SIGTERM, signal.SIGINT, signal.SIGHUP):
        signal.signal(sig, lambda s, f: sys.exit(128 + s))
    try:
        code = chaos.main()
    except Failure as e:
        log(f"FAIL: {e}")
    finally:
        chaos.cleanup()
        if code != 0 or chaos.keep:
            for name in ("server", *LEARNERS, *EVALUATORS, ROGUE):
                path = os.path.join(chaos.work, f"{name}.log")
                if code != 0 and os.path.exists(path):
                    with open(path, errors="replace") as f:
                        tail = f.read().splitlines()[-8:]
                    log(f"--- {path}")
                    for line in tail:
                        print(line, file=sys.stderr)
            log(f"scratch kept in {chaos.work}")
        else:
            shutil.rmtree(chaos.work, ignore_errors=True)
    return code


if __name__ == "__main__":
    sys.exit(main())
