#!/usr/bin/python3
"""The Lab in a real browser (ctest label `browser`; docs/distributed.md).

Starts scoe-server (with a token and --http-listen), a learner and an
evaluator from the build directory, submits a small job named
`<img src=x onerror=alert(1)>` and drives headless Chromium (Debian's
chromium + chromium-driver, python3-selenium) through every page: the login
form, the jobs list, the job page while its curve gains points and once it has
finished (its population grid and the path view of one member, stepped), the
failure atlas of a second job that certifies, the workers and the sweeps. The numbers on the page must equal
`scoe status` / `scoe results` of the same job, every grid must have rows x
cols cells with the obstacles of hardest.csv, user-named things must show as
text, and without the token every page and API call must answer 401 (and a
POST to the API 405). Screenshots go to <build>/browser/lab-*.png.

Usage: lab_test.py <build dir>. Exit 77 (skipped) when Chromium, chromedriver
or selenium is missing. Bounded in time; always kills what it started.
"""
import csv
import http.client
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

BUILD = os.path.abspath(sys.argv[1] if len(sys.argv) > 1 else ".")
SCOE = os.path.join(BUILD, "client", "scoe")
SERVER = os.path.join(BUILD, "server", "scoe-server")
WORKER = os.path.join(BUILD, "worker", "scoe-worker")
SHOTS = os.path.join(BUILD, "browser")
TOKEN = "lab-test-token-1234"
XSS = "<img src=x onerror=alert(1)>"
SWEEP_NAME = "<b>arms</b> & co"
# Long enough for the page to see the curve grow (a snapshot every 20 of
# 160 episodes: 9 points), short enough for a loaded 2-core machine.
SPEC = """preset: "quick"
episodes: 160
ga { mu: 10 generations: 3 tournament: 5 }
eval { test_count: 50 snapshot_every: 20 hardest_count: 5 }
eval_unit_size: 10
"""
# A job on a 3x5 layout that certifies at every snapshot (the atlas).
CERTIFY_SPEC = os.path.join(os.path.dirname(os.path.abspath(__file__)),
                            "certify_job.textproto")
SWEEP = """name: "%s"
base { preset: "quick" episodes: 20 ga { mu: 10 generations: 1 }
       eval { test_count: 20 snapshot_every: 20 hardest_count: 3 } }
axes { field: "seed" range { from: 1 to: 2 } }
""" % SWEEP_NAME.replace('"', '\\"')
TOTAL_SECONDS = 420
START = time.monotonic()


def left():
    return TOTAL_SECONDS - (time.monotonic() - START)


def log(msg):
    print("[%6.1fs] %s" % (time.monotonic() - START, msg), flush=True)


class Failure(Exception):
    pass


def check(cond, what):
    if not cond:
        raise Failure(what)
    log("ok: " + what)


def wait_for(pred, what, timeout):
    deadline = time.monotonic() + min(timeout, max(left(), 1))
    last = None
    while time.monotonic() < deadline:
        try:
            v = pred()
            if v:
                return v
        except Exception as e:  # pages mid-update, processes starting
            last = e
        time.sleep(0.25)
    raise Failure("timed out waiting for %s (%s)" % (what, last))


def request(port, method, path, headers=None, body=None):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    try:
        c.request(method, path, body=body, headers=headers or {})
        r = c.getresponse()
        return r.status, dict(r.getheaders()), r.read().decode()
    finally:
        c.close()


def run(args, **kw):
    r = subprocess.run(args, capture_output=True, text=True, timeout=120, **kw)
    if r.returncode != 0:
        raise Failure("%s failed (%d): %s" % (" ".join(args), r.returncode,
                                              r.stderr))
    return r.stdout


def main():
    try:
        from selenium import webdriver
        from selenium.common.exceptions import NoAlertPresentException
        from selenium.webdriver.chrome.service import Service
        from selenium.webdriver.common.by import By
    except ImportError:
        print("SKIPPED: python3-selenium is not installed")
        return 77
    chromium = shutil.which("chromium")
    driver_bin = shutil.which("chromedriver")
    if not chromium or not driver_bin:
        print("SKIPPED: chromium / chromium-driver are not installed")
        return 77
    for b in (SCOE, SERVER, WORKER):
        if not os.path.exists(b):
            raise Failure("missing binary " + b)
    os.makedirs(SHOTS, exist_ok=True)
    work = tempfile.mkdtemp(prefix="scoe-lab-test-")
    procs = []
    driver = None

    # The server keeps the certifying job's optima in its own cache here.
    env = dict(os.environ, XDG_CACHE_HOME=os.path.join(work, "cache"))

    def start(args, name):
        p = subprocess.Popen(args, stdout=subprocess.DEVNULL,
                             stderr=open(os.path.join(work, name + ".log"), "w"),
                             start_new_session=True, env=env)
        procs.append(p)
        return p

    try:
        tok = os.path.join(work, "token")
        with open(tok, "w") as f:
            f.write(TOKEN)
        os.chmod(tok, 0o600)  # token files must be their owner's only
        start([SERVER, "--listen", "127.0.0.1:0", "--port-file",
               os.path.join(work, "port"), "--data-dir",
               os.path.join(work, "data"), "--token-file", tok,
               "--http-listen", "127.0.0.1:0", "--http-port-file",
               os.path.join(work, "hport")], "server")

        def read_port(name):
            with open(os.path.join(work, name)) as f:
                return int(f.read().strip())
        grpc_port = wait_for(lambda: read_port("port"), "the gRPC port", 60)
        port = wait_for(lambda: read_port("hport"), "the Lab's port", 60)
        addr = "127.0.0.1:%d" % grpc_port
        remote = ["--server", addr, "--token-file", tok]
        base = "http://127.0.0.1:%d" % port
        auth = {"Authorization": "Bearer " + TOKEN}

        # ---- The job, submitted before any worker: it waits. ----
        spec = os.path.join(work, "spec.textproto")
        with open(spec, "w") as f:
            f.write(SPEC)
        job = run([SCOE, "submit", "--config", spec, "--seed", "7", "--name",
                   XSS] + remote).strip().splitlines()[-1]
        log("submitted job " + job)
        cjob = run([SCOE, "submit", "--config", CERTIFY_SPEC, "--seed", "3", "--name",
                    "certified"] + remote).strip().splitlines()[-1]
        log("submitted job %s (certifies)" % cjob)

        # ---- Without the token: 401 everywhere; the API is GET only. ----
        for path in ["/", "/jobs/" + job, "/jobs/%s/atlas" % job, "/workers",
                     "/sweeps", "/assets/lab.js", "/api/v1/jobs",
                     "/api/v1/jobs/" + job, "/api/v1/jobs/%s/curve" % job,
                     "/api/v1/jobs/%s/population" % job,
                     "/api/v1/jobs/%s/certify" % job,
                     "/api/v1/jobs/%s/episode?scenario=0" % job,
                     "/api/v1/workers", "/api/v1/sweeps"]:
            code, headers, _ = request(port, "GET", path)
            check(code == 401, "GET %s without the token answers 401" % path)
            check("default-src 'self'" in
                  headers.get("Content-Security-Policy", ""),
                  "GET %s carries the Content-Security-Policy" % path)
        code, _, _ = request(port, "GET", "/api/v1/jobs",
                          {"Authorization": "Bearer wrong"})
        check(code == 401, "a wrong token answers 401")
        code, _, _ = request(port, "POST", "/login",
                          {"Content-Type": "application/x-www-form-urlencoded"},
                          "token=wrong")
        check(code == 401, "logging in with a wrong token answers 401")
        for method in ["POST", "PUT", "DELETE", "PATCH"]:
            code, headers, body = request(port, method, "/api/v1/jobs", auth, "{}")
            check(code == 405 and headers.get("Allow") == "GET",
                  "%s /api/v1/jobs answers 405 (Allow: GET)" % method)
        code, _, body = request(port, "GET", "/api/v1/nothing", auth)
        check(code == 404 and '"error"' in body, "an unknown API path is 404")
        code, _, body = request(port, "GET", "/api/v1/jobs/nojob", auth)
        check(code == 404, "an unknown job is 404")
        for q in ["", "?scenario=", "?scenario=-1", "?scenario=229765",
                  "?scenario=x"]:
            code, _, body = request(port, "GET", "/api/v1/jobs/%s/episode%s"
                                    % (job, q), auth)
            check(code == 400 and "0..229764" in body,
                  "episode%s is 400 naming the range" % q)
        for method in ["POST", "DELETE"]:
            code, _, _ = request(port, method, "/api/v1/jobs/%s/episode"
                                 "?scenario=0" % job, auth)
            check(code == 405, "%s on the episode API answers 405" % method)

        # ---- The browser. ----
        opts = webdriver.ChromeOptions()
        opts.binary_location = chromium
        for a in ["--headless=new", "--disable-gpu", "--disable-dev-shm-usage",
                  "--window-size=1280,1100", "--no-first-run"]:
            opts.add_argument(a)
        if os.geteuid() == 0:
            opts.add_argument("--no-sandbox")
        driver = webdriver.Chrome(service=Service(driver_bin), options=opts)
        driver.set_page_load_timeout(60)

        def ready():
            wait_for(lambda: driver.execute_script(
                "return document.body.dataset.ready === '1'"), "the page", 60)
            return driver.execute_script("return window.labReadyMs")

        def no_alert():
            try:
                driver.switch_to.alert
                return False
            except NoAlertPresentException:
                return True

        def shot(name):
            driver.save_screenshot(os.path.join(SHOTS, "lab-%s.png" % name))

        driver.get(base + "/")
        check(driver.find_elements(By.ID, "token"),
              "without a session the browser gets the login form")
        shot("login")
        driver.find_element(By.ID, "token").send_keys(TOKEN)
        driver.find_element(By.ID, "login").click()
        wait_for(lambda: driver.find_elements(By.ID, "jobs"), "the jobs page", 60)
        ms = ready()
        log("jobs page usable after %.0f ms" % ms)
        cookie = driver.get_cookie("scoe_lab_session")
        check(cookie and cookie.get("httpOnly") and
              cookie.get("sameSite") == "Strict",
              "the session cookie is HttpOnly, SameSite=Strict")
        check(TOKEN not in cookie["value"] and TOKEN not in driver.current_url,
              "the token is in neither the cookie nor the URL")
        row = wait_for(lambda: driver.find_element(
            By.CSS_SELECTOR, "tr[data-job='%s']" % job), "the job's row", 30)
        name = row.find_element(By.CSS_SELECTOR, "td[data-field='name']")
        check(name.text == XSS, "the job's name shows as text: " + name.text)
        check(not driver.find_elements(By.CSS_SELECTOR, "main img"),
              "the name made no <img> element")
        check(no_alert(), "no alert ran")

        # ---- The job page, live. ----
        driver.get(base + "/jobs/" + job)
        ms = ready()
        log("job page usable after %.0f ms" % ms)

        def points():
            return int(driver.find_element(By.ID, "curve-chart")
                       .get_attribute("data-points") or 0)
        first = points()
        log("curve points before the workers start: %d" % first)
        start([WORKER, "--role", "learner"] + remote, "learner")
        start([WORKER, "--role", "evaluator"] + remote, "evaluator")

        def field(k):
            return driver.find_element(
                By.CSS_SELECTOR, "dd[data-field='%s']" % k).text
        wait_for(lambda: points() >= first + 2 and field("state") == "running",
                 "the curve to gain points while the job runs", 180)
        log("curve has %d points while running" % points())
        shot("job-running")
        wait_for(lambda: field("state") == "succeeded", "the job to finish",
                 240)
        # One more poll has drawn everything of the finished job.
        wait_for(lambda: points() == 9, "the 9 points of the finished curve", 30)
        check(driver.find_element(By.ID, "job-name").text == "(%s)" % XSS,
              "the job page shows the name as text")
        check(not driver.find_elements(By.CSS_SELECTOR, "main img") and
              no_alert(), "no <img>, no alert on the job page")

        # Numbers against `scoe status` and `scoe results`.
        status = run([SCOE, "status", job] + remote)
        m = re.search(r"episodes (\d+)/(\d+)", status)
        check(field("episodes") == "%s/%s" % m.groups(),
              "episodes equal scoe status: " + field("episodes"))
        m = re.search(r"last test: score (\S+) success (\S+) gap (\S+)", status)
        check((field("test score"), field("test success"), field("test gap"))
              == m.groups(), "test score/success/gap equal scoe status: %s"
              % (m.groups(),))
        check(re.search(r"\): (\w+)", status).group(1) == field("state"),
              "state equals scoe status")
        results = os.path.join(work, "results")
        run([SCOE, "results", job, "--out", results] + remote)
        with open(os.path.join(results, "curve.csv")) as f:
            want = [[r["episodes"], r["success_rate"], r["mean_score"],
                     r["mean_gap"], r["model_version"]]
                    for r in csv.DictReader(f)]
        # The first five columns; the certification's are empty for this job.
        cells = [[td.text for td in tr.find_elements(By.TAG_NAME, "td")]
                 for tr in driver.find_elements(By.CSS_SELECTOR, "#curve tbody tr")]
        got = [c[:5] for c in cells]
        check(got == want, "the curve table equals curve.csv (%d rows)"
              % len(want))
        check(all(c[5:] == ["", "", ""] for c in cells),
              "no certification columns for a job that does not certify")
        with open(os.path.join(results, "hardest.csv")) as f:
            hardest = [r["scenario"] for r in csv.DictReader(f)]
        cards = driver.find_elements(By.CSS_SELECTOR, "#hardest .grid-card")
        check([c.get_attribute("data-scenario") for c in cards] == hardest,
              "the grids are hardest.csv's scenarios, in order")
        for i, card in enumerate(cards):
            svg = card.find_element(By.TAG_NAME, "svg")
            rows = int(svg.get_attribute("data-rows"))
            cols = int(svg.get_attribute("data-cols"))
            cells = card.find_elements(By.CSS_SELECTOR, "rect.cell")
            check((rows, cols) == (7, 8) and len(cells) == rows * cols,
                  "grid %d has rows x cols = %d cells" % (i, len(cells)))
            obst = {(int(c.get_attribute("data-x")), int(c.get_attribute("data-y")))
                    for c in cards[i].find_elements(By.CSS_SELECTOR,
                                                    "rect.obstacle")}
            want_obst = {tuple(int(v) for v in xy.split(","))
                         for xy in hardest[i].split(";")}
            check(obst == want_obst, "grid %d's obstacles are at %s"
                  % (i, hardest[i]))
        # Every cell of the first grid as `scoe render` draws it.
        ascii = run([SCOE, "render", "--scenario", hardest[0]]).splitlines()[2:9]
        kinds = {"#": "obstacle", "@": "agent", ".": "free"}
        for c in cards[0].find_elements(By.CSS_SELECTOR, "rect.cell"):
            x, y = int(c.get_attribute("data-x")), int(c.get_attribute("data-y"))
            ch = ascii[x][5 + 2 * y]
            kind = c.get_attribute("class").split()[1]
            if kind != kinds.get(ch, "ws"):
                raise Failure("cell (%d, %d) is %s, scoe render says %r"
                              % (x, y, kind, ch))
        log("ok: the first grid matches scoe render cell by cell")
        driver.execute_script("window.scrollTo(0, 0)")
        shot("job")
        driver.execute_script(
            "document.getElementById('hardest').scrollIntoView()")
        shot("job-hardest")

        # ---- The population now, and one member's path view. ----
        code, _, body = request(port, "GET", "/api/v1/jobs/%s/population" % job,
                                auth)
        pop = json.loads(body)
        members = pop.get("members", [])
        check(code == 200 and len(members) == 10,
              "the population API lists ga.mu = 10 members")
        picks = wait_for(lambda: driver.find_elements(
            By.CSS_SELECTOR, "#population .grid-card"), "the population grid",
            30)
        check([p.get_attribute("data-scenario-id") for p in picks] ==
              [str(m["id"]) for m in members],
              "the population grid shows the API's members, in order")
        for p, m in zip(picks, members):
            obst = {(int(c.get_attribute("data-x")),
                     int(c.get_attribute("data-y")))
                    for c in p.find_elements(By.CSS_SELECTOR, "rect.obstacle")}
            want = {tuple(int(v) for v in xy.split(","))
                    for xy in m["text"].split(";")}
            if obst != want:
                raise Failure("member %s: obstacles %s, want %s"
                              % (m["id"], obst, want))
        log("ok: every population grid has its member's obstacles")
        driver.execute_script(
            "document.getElementById('population').scrollIntoView()")
        shot("job-population")
        picks[0].click()
        gsvg = wait_for(lambda: driver.find_element(By.ID, "greedy-grid"),
                        "the path view", 30)
        psvg = driver.find_element(By.ID, "plan-grid")
        check(len(gsvg.find_elements(By.CSS_SELECTOR, "rect.cell")) == 56 and
              len(psvg.find_elements(By.CSS_SELECTOR, "rect.cell")) == 56,
              "the path view draws both grids (7 x 8 cells)")
        code, _, body = request(port, "GET", "/api/v1/jobs/%s/episode?scenario=%s"
                                % (job, members[0]["id"]), auth)
        ep = json.loads(body)

        def mark(svg):
            m = svg.find_element(By.CSS_SELECTOR, "circle.agent-mark")
            return (m.get_attribute("cx"), m.get_attribute("cy"),
                    svg.get_attribute("data-agent-cell"))
        at0 = mark(psvg)
        check(at0[2] == str(ep["plan"]["cells"][0]),
              "step 0: the plan's agent is at the start")
        driver.find_element(By.ID, "step-next").click()
        at1 = mark(psvg)
        moved = ep["plan"]["cells"][1] != ep["plan"]["cells"][0]
        check(at1[2] == str(ep["plan"]["cells"][1]) and
              (at1[:2] != at0[:2]) == moved,
              "next: the plan's agent is at its cell after step 1 (moved: %s)"
              % moved)
        driver.find_element(By.ID, "step-end").click()
        last = len(ep["plan"]["cells"]) - 1
        check(mark(psvg)[2] == str(ep["plan"]["cells"][last]),
              "end: the plan's agent is at its last cell")
        g = ep["greedy"]["cells"]
        check(mark(gsvg)[2] == str(g[-1]),
              "end: the greedy agent is at its last recorded cell")
        if ep["greedy"].get("looped"):
            check(len(gsvg.find_elements(By.CSS_SELECTOR, "rect.loop-cell")) ==
                  len(ep["greedy"]["loopCells"]), "the loop's cells are marked")
        driver.execute_script(
            "document.getElementById('path-view').scrollIntoView()")
        driver.execute_script(
            "document.getElementById('step-slider').value = '2';"
            "document.getElementById('step-slider')"
            ".dispatchEvent(new Event('input'))")
        check(driver.find_element(By.ID, "step-label").text.startswith(
            "step 2 /"), "the slider steps the view")
        shot("path")

        # ---- The failure atlas of the job that certifies. ----
        wait_for(lambda: "succeeded" in run([SCOE, "status", cjob] + remote),
                 "the certifying job to finish", 180)
        code, _, body = request(port, "GET", "/api/v1/jobs/%s/certify" % cjob,
                                auth)
        cert = json.loads(body)
        check(code == 200 and cert.get("certified"),
              "the certifying job has a certify report")
        report = cert["report"]
        cres = os.path.join(work, "cresults")
        run([SCOE, "results", cjob, "--out", cres] + remote)
        with open(os.path.join(cres, "curve.csv")) as f:
            crows = list(csv.DictReader(f))
        check(int(crows[-1]["whole_space_failed"]) ==
              int(report.get("failed", 0)),
              "the report's failed count is curve.csv's last whole_space_failed "
              "(%s)" % report.get("failed", 0))
        # Its chart draws whole-space and sealed-half success at every
        # certified snapshot (it trains on the sealed split's training half).
        driver.get(base + "/jobs/%s" % cjob)
        ready()
        certified = sum(1 for r in crows if r["whole_space_success_rate"] != "nan")
        sealed = sum(1 for r in crows if r.get("sealed_success_rate", "nan") != "nan")
        canvas = lambda: driver.find_element(By.ID, "curve-chart")
        wait_for(lambda: canvas().get_attribute("data-certified-points") ==
                 str(certified), "the chart's certified points", 30)
        check(certified > 0 and sealed == certified and
              canvas().get_attribute("data-sealed-points") == str(sealed),
              "the chart draws %d whole-space and %d sealed-half points, as "
              "curve.csv has them" % (certified, sealed))
        driver.get(base + "/jobs/%s/atlas" % cjob)
        ms = ready()
        log("atlas page usable after %.0f ms" % ms)
        wait_for(lambda: field("failed") == str(report.get("failed", 0)),
                 "the atlas's failed count", 30)
        log("ok: the atlas's failed count equals the certify report's")
        heat = driver.find_elements(By.CSS_SELECTOR, "#heat-svg rect.cell")
        counts = [int(c.get_attribute("data-count")) for c in heat]
        check(len(heat) == 15 and counts == [int(v) for v in
              report["atlas"].get("obstacleCounts", [])],
              "the heat map has the atlas's 15 per-cell counts")
        worst = report["atlas"].get("worst", [])
        cards = driver.find_elements(By.CSS_SELECTOR, ".atlas-card")
        check(len(cards) == len(worst), "the atlas draws its %d worst failures"
              % len(worst))
        groups = driver.find_elements(By.CSS_SELECTOR, ".atlas-group")
        check(len(groups) == len({f.get("loopKey") for f in worst}),
              "the failures are grouped by where the loop happens (%d groups)"
              % len(groups))
        shot("atlas")

        # ---- Workers. ----
        driver.get(base + "/workers")
        ready()
        roles = sorted(td.text for td in driver.find_elements(
            By.CSS_SELECTOR, "#workers td[data-field='role']"))
        check(roles == ["evaluator", "learner"], "the workers page lists both "
              "workers: %s" % roles)
        shot("workers")

        # ---- Sweeps. ----
        sweep_file = os.path.join(work, "sweep.textproto")
        with open(sweep_file, "w") as f:
            f.write(SWEEP)
        run([SCOE, "sweep", "submit", sweep_file] + remote)
        driver.get(base + "/sweeps")
        ready()
        section = wait_for(lambda: driver.find_element(
            By.CSS_SELECTOR, "section[data-sweep]"), "the sweep", 30)
        check(section.find_element(By.CLASS_NAME, "sweep-name").text ==
              SWEEP_NAME, "the sweep's name shows as text")
        check(not driver.find_elements(By.CSS_SELECTOR, "main b"),
              "the sweep's name made no <b> element")
        arms = section.find_elements(By.CSS_SELECTOR, "tbody tr")
        check(len(arms) == 2, "the sweep shows its 2 arms")
        shot("sweeps")
        driver.get(base + "/")
        ready()
        wait_for(lambda: len(driver.find_elements(
            By.CSS_SELECTOR, "#jobs tbody tr")) == 4, "4 jobs listed", 30)
        shot("jobs")

        # ---- A browser without the session cookie is sent to log in. ----
        driver.delete_all_cookies()
        driver.get(base + "/workers")
        check(driver.find_elements(By.ID, "token") and
              not driver.find_elements(By.ID, "workers"),
              "without the cookie the page is the login form")
        log("PASSED in %.0f s" % (time.monotonic() - START))
        return 0
    except Failure as e:
        log("FAILED: %s" % e)
        for name in ("server", "learner", "evaluator"):
            p = os.path.join(work, name + ".log")
            if os.path.exists(p):
                print("---- %s.log (tail) ----" % name)
                with open(p) as f:
                    print("".join(f.readlines()[-20:]))
        if driver is not None:
            try:
                driver.save_screenshot(os.path.join(SHOTS, "lab-failure.png"))
            except Exception:
                pass
        return 1
    finally:
        if driver is not None:
            try:
                driver.quit()
            except Exception:
                pass
        for p in procs:
            if p.poll() is None:
                p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    sys.exit(main())
