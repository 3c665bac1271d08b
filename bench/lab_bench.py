#!/usr/bin/python3
"""The Lab's three figures (docs/distributed.md, "The Lab"):

1. API latency with 100 jobs on the server: one job run to the end by a
   learner and an evaluator (so that it has a curve, hardest scenarios and a
   population), one more on a 3x5 layout that certifies (so that it has a
   certify report with its failure atlas), then 98 more submitted with no
   worker left (they sit running, with their coordinators and test sets in
   memory). The computed views are in: the population now (scored against
   the current model, cached per model version), a scenario's episode
   (greedy path and optimal plan, computed per request), the certify report. Each endpoint is asked N times in
   a row over one keep-alive connection; p50 / p99 / max in ms.
2. A page's time to usable on loopback: headless Chromium loads the jobs page
   (100 rows), the finished job's page (chart, table, 5 grids, 10 population
   grids) and the certified job's failure atlas R times each; "usable" is the moment lab.js has drawn the first answer
   (window.labReadyMs, ms since navigation start).
3. The server's CPU for one open page: the server's utime + stime
   (/proc/<pid>/stat) over S seconds with no page open, then with the jobs
   page open (it polls every 2 s), then with a running job's page open.

Usage: lab_bench.py <build dir> [--requests N] [--loads R] [--seconds S]
Kills everything it started.
"""
import argparse
import http.client
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

SPEC = """preset: "quick"
episodes: 40
ga { mu: 10 generations: 3 tournament: 5 }
eval { test_count: 50 snapshot_every: 20 hardest_count: 5 }
eval_unit_size: 10
"""
# The Lab's browser test's certifying job (3x5 layout, certify_every).
CERTIFY_SPEC = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..",
                            "tests", "browser", "certify_job.textproto")


def cpu_seconds(pid):
    with open("/proc/%d/stat" % pid) as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("build")
    ap.add_argument("--requests", type=int, default=500)
    ap.add_argument("--loads", type=int, default=5)
    ap.add_argument("--seconds", type=float, default=60)
    a = ap.parse_args()
    b = os.path.abspath(a.build)
    scoe = os.path.join(b, "client", "scoe")
    work = tempfile.mkdtemp(prefix="scoe-lab-bench-")
    procs = []
    driver = None

    env = dict(os.environ, XDG_CACHE_HOME=os.path.join(work, "cache"))

    def start(args, name):
        p = subprocess.Popen(args, stdout=subprocess.DEVNULL,
                             stderr=open(os.path.join(work, name), "w"),
                             env=env)
        procs.append(p)
        return p

    def wait_file(name):
        path = os.path.join(work, name)
        for _ in range(600):
            if os.path.exists(path) and open(path).read().strip():
                return int(open(path).read())
            time.sleep(0.1)
        raise SystemExit("no " + name)

    try:
        server = start([os.path.join(b, "server", "scoe-server"), "--listen",
                        "127.0.0.1:0", "--port-file",
                        os.path.join(work, "port"), "--data-dir",
                        os.path.join(work, "data"), "--http-listen",
                        "127.0.0.1:0", "--http-port-file",
                        os.path.join(work, "hport")], "server.log")
        addr = "127.0.0.1:%d" % wait_file("port")
        port = wait_file("hport")
        spec = os.path.join(work, "spec.textproto")
        open(spec, "w").write(SPEC)

        def submit(i, config=spec):
            for _ in range(3):  # a loaded machine may miss a deadline
                r = subprocess.run([scoe, "submit", "--server", addr,
                                    "--config", config, "--seed", str(i),
                                    "--name", "bench-%d" % i],
                                   capture_output=True, text=True)
                if r.returncode == 0:
                    return r.stdout.strip().splitlines()[-1]
                print("submit %d failed: %s" % (i, r.stderr.strip()))
            raise SystemExit("cannot submit job %d" % i)
        workers = [start([os.path.join(b, "worker", "scoe-worker"), "--server",
                          addr, "--role", r], r + ".log")
                   for r in ("learner", "evaluator")]
        first = submit(1)
        certified = submit(2, CERTIFY_SPEC)
        for job in (first, certified):
            subprocess.run([scoe, "watch", job, "--server", addr],
                           capture_output=True, check=True, timeout=600)
        for w in workers:
            w.terminate()
            w.wait()
        t0 = time.monotonic()
        for i in range(3, 101):
            submit(i)
        print("submitted 98 more jobs in %.1f s" % (time.monotonic() - t0))

        conn = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
        conn.request("GET", "/api/v1/jobs/%s/population" % first)
        member = json.loads(conn.getresponse().read())["members"][0]["id"]
        paths = ["/api/v1/jobs", "/api/v1/jobs/" + first,
                 "/api/v1/jobs/%s/curve" % first,
                 "/api/v1/jobs/%s/hardest" % first,
                 "/api/v1/jobs/%s/population" % first,
                 "/api/v1/jobs/%s/episode?scenario=%d" % (first, member),
                 "/api/v1/jobs/%s/certify" % certified,
                 "/api/v1/jobs/j50", "/api/v1/jobs/j50/curve",
                 "/api/v1/jobs/j50/population", "/api/v1/workers",
                 "/api/v1/sweeps"]
        every = []
        print("%-44s %8s %8s %8s %9s" % ("endpoint", "p50 ms", "p99 ms",
                                         "max ms", "bytes"))
        for path in paths:
            ms = []
            size = 0
            for _ in range(a.requests):
                t = time.perf_counter()
                conn.request("GET", path)
                r = conn.getresponse()
                body = r.read()
                ms.append(1000 * (time.perf_counter() - t))
                assert r.status == 200, (path, r.status)
                size = len(body)
            every += ms
            ms.sort()
            print("%-44s %8.2f %8.2f %8.2f %9d" % (
                path, ms[len(ms) // 2], ms[int(0.99 * len(ms)) - 1], ms[-1],
                size))
        every.sort()
        print("all %d requests: p99 %.2f ms" % (len(every),
              every[int(0.99 * len(every)) - 1]))

        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
        opts = webdriver.ChromeOptions()
        opts.binary_location = shutil.which("chromium")
        for arg in ["--headless=new", "--disable-gpu",
                    "--disable-dev-shm-usage", "--window-size=1280,1100"]:
            opts.add_argument(arg)
        if os.geteuid() == 0:
            opts.add_argument("--no-sandbox")
        driver = webdriver.Chrome(service=Service(shutil.which("chromedriver")),
                                  options=opts)
        base = "http://127.0.0.1:%d" % port

        def load(path):
            driver.get(base + path)
            for _ in range(400):
                v = driver.execute_script(
                    "return document.body.dataset.ready === '1' ? "
                    "window.labReadyMs : null")
                if v is not None:
                    return v
                time.sleep(0.05)
            raise SystemExit("page never ready: " + path)
        for path in ["/", "/jobs/" + first, "/jobs/%s/atlas" % certified]:
            load(path)  # warm (assets cached afterwards, as for a user)
            t = sorted(load(path) for _ in range(a.loads))
            print("page %-14s time to usable: median %.0f ms, max %.0f ms "
                  "(%d loads)" % (path, statistics.median(t), t[-1], a.loads))

        def cpu_over(label):
            c0, t0 = cpu_seconds(server.pid), time.monotonic()
            time.sleep(a.seconds)
            c1, t1 = cpu_seconds(server.pid), time.monotonic()
            pct = 100 * (c1 - c0) / (t1 - t0)
            print("server CPU, %-32s %.2f%% of a core over %.0f s" % (
                label + ":", pct, t1 - t0))
            return pct
        driver.get("about:blank")
        idle = cpu_over("no page open")
        load("/")
        jobs = cpu_over("the jobs page open (100 jobs)")
        load("/jobs/j50")
        job = cpu_over("a running job's page open")
        print("one open page costs the server: jobs page %.2f%%, job page "
              "%.2f%% of a core (above idle)" % (jobs - idle, job - idle))
        return 0
    finally:
        if driver is not None:
            driver.quit()
        for p in procs:
            if p.poll() is None:
                p.terminate()
                p.wait()
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
