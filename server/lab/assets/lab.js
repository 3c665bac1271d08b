// The Lab's pages (server/lab/lab_server.h): one script for every page,
// chosen by the URL path. Everything comes from the JSON API (/api/v1/);
// user-named things (job and sweep names) go into the page as text nodes
// only, never as markup. A page polls every 2 s while something it shows
// is running or queued, and stops once it has ended.
'use strict';
(function () {
  const POLL_MS = 2000;
  const main = document.getElementById('main');

  // el('td', {class: 'num', 'data-field': 'state'}, 'text', childNode, ...)
  function el(tag, attrs, ...children) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === 'class') e.className = v;
      else e.setAttribute(k, v);
    }
    for (const c of children) {
      if (c !== null && c !== undefined) e.append(c);  // strings as text
    }
    return e;
  }
  function link(href, text) { return el('a', {href: href}, text); }

  async function api(path) {
    const r = await fetch('/api/v1/' + path,
                          {credentials: 'same-origin', cache: 'no-store'});
    if (r.status === 401) {
      location.href = '/login';
      throw new Error('not logged in');
    }
    const body = await r.json();
    if (!r.ok) throw new Error(body.error || ('HTTP ' + r.status));
    return body;
  }

  function stateName(s) {
    return (s || 'JOB_STATE_UNSPECIFIED').replace('JOB_STATE_', '')
        .toLowerCase();
  }
  function live(s) {
    const n = stateName(s);
    return n === 'running' || n === 'queued';
  }
  function num(v) { return v === undefined ? 0 : Number(v); }
  function fixed(v, d) { return num(v).toFixed(d); }
  // The numbers as `scoe status` prints them.
  function successText(t) {
    return t ? (100 * num(t.successRate)).toFixed(1) + '%' : '-';
  }
  function scoreText(t) { return t ? fixed(t.meanScore, 1) : '-'; }
  function gapText(t) { return t ? fixed(t.meanGap, 1) : '-'; }
  function eta(j) {
    const done = num(j.episodes), total = num(j.totalEpisodes);
    if (stateName(j.state) !== 'running' || done <= 0 || total <= done) {
      return '-';
    }
    return Math.round(num(j.wallSeconds) * (total - done) / done) + ' s';
  }
  function stateCell(j) {
    const n = stateName(j.state);
    return el('td', {class: 'state-' + n, 'data-field': 'state'}, n);
  }
  function stamp() {
    document.getElementById('updated').textContent =
        'updated ' + new Date().toLocaleTimeString();
  }
  function showError(e) {
    let p = document.getElementById('error');
    if (!p) {
      p = el('p', {id: 'error', class: 'error'});
      main.prepend(p);
    }
    p.textContent = String(e.message || e);
  }
  function ready() {
    if (!document.body.dataset.ready) {
      document.body.dataset.ready = '1';
      window.labReadyMs = performance.now();
    }
  }
  // Runs `step` now and every POLL_MS while it returns true.
  async function poll(step) {
    let again = true;
    try {
      again = await step();
      const e = document.getElementById('error');
      if (e) e.remove();
      stamp();
    } catch (e) {
      showError(e);
    }
    ready();
    if (again) setTimeout(() => poll(step), POLL_MS);
  }
  // Replaces `node`'s children only when `key` changed (no redraw, no work,
  // for an unchanged answer).
  function update(node, key, build) {
    if (node.dataset.key === key) return;
    node.dataset.key = key;
    node.replaceChildren(...build());
  }

  // ---- Jobs ----
  function jobsPage() {
    document.title = 'SCoE Lab: jobs';
    const body = el('tbody');
    main.replaceChildren(
        el('h1', {}, 'Jobs'),
        el('table', {id: 'jobs'},
           el('thead', {}, el('tr', {}, ...[
             'job', 'name', 'state', 'mode', 'progress', 'ETA', 'phase',
             'generation', 'test success', 'score', 'gap', 'numerics', 'links'
           ].map((h) => el('th', {}, h)))),
           body));
    poll(async () => {
      const list = await api('jobs');
      const jobs = list.jobs || [];
      update(body, JSON.stringify(jobs), () => jobs.map((j) => {
        const done = num(j.episodes), total = num(j.totalEpisodes);
        const pct = total > 0 ? ' (' + Math.floor(100 * done / total) + '%)'
                              : '';
        return el('tr', {'data-job': j.jobId},
          el('td', {'data-field': 'job'}, link('/jobs/' + encodeURIComponent(j.jobId), j.jobId)),
          el('td', {'data-field': 'name'}, j.name),
          stateCell(j),
          el('td', {'data-field': 'mode'}, j.mode),
          el('td', {class: 'num', 'data-field': 'progress'},
             done + '/' + total + pct),
          el('td', {class: 'num', 'data-field': 'eta'}, eta(j)),
          el('td', {'data-field': 'phase'}, j.phase),
          el('td', {class: 'num', 'data-field': 'generation'},
             String(num(j.generation))),
          el('td', {class: 'num', 'data-field': 'success'},
             successText(j.lastTest)),
          el('td', {class: 'num', 'data-field': 'score'}, scoreText(j.lastTest)),
          el('td', {class: 'num', 'data-field': 'gap'}, gapText(j.lastTest)),
          el('td', {'data-field': 'numerics'}, j.numericsFingerprint || '-'),
          el('td', {}, link('/jobs/' + encodeURIComponent(j.jobId), 'page'), ' ',
             link('/api/v1/jobs/' + encodeURIComponent(j.jobId), 'json')));
      }));
      if (jobs.length === 0) {
        body.replaceChildren(el('tr', {}, el('td', {colspan: '13', class: 'muted'},
                                             'No jobs yet: scoe submit --server ...')));
        body.dataset.key = '';
      }
      return true;  // new jobs may come
    });
  }

  // ---- A job ----
  function makeChart(canvas, datasets, scales) {
    if (typeof Chart === 'undefined') return null;
    return new Chart(canvas, {
      type: 'line',
      data: {labels: [], datasets: datasets},
      options: {animation: false, responsive: true, maintainAspectRatio: false,
                interaction: {mode: 'index', intersect: false},
                scales: scales},
    });
  }

  function jobPage(id) {
    document.title = 'SCoE Lab: job ' + id;
    const name = el('span', {id: 'job-name'});
    const summary = el('dl', {class: 'summary', id: 'summary'});
    const curveCanvas = el('canvas', {id: 'curve-chart'});
    const roundsCanvas = el('canvas', {id: 'rounds-chart'});
    const roundsBox = el('div', {class: 'chart-box', hidden: ''}, roundsCanvas);
    const curveBody = el('tbody');
    const grids = el('div', {class: 'grids', id: 'hardest'});
    const enc = encodeURIComponent(id);
    main.replaceChildren(
        el('h1', {}, 'Job ' + id + ' ', name),
        summary,
        el('h2', {}, 'Test curve (success %, mean score and optimality gap vs episodes)'),
        el('div', {class: 'chart-box'}, curveCanvas),
        el('h2', {}, 'GA rounds (distinct scenarios, mean distance)'),
        roundsBox,
        el('h2', {}, 'Curve points'),
        el('table', {id: 'curve'},
           el('thead', {}, el('tr', {}, ...['episodes', 'success_rate',
             'mean_score', 'mean_gap', 'model_version'].map((h) => el('th', {}, h)))),
           curveBody),
        el('h2', {}, 'Hardest test scenarios (last snapshot)'),
        grids,
        el('p', {class: 'muted'}, 'API: ',
           link('/api/v1/jobs/' + enc, 'status'), ' · ',
           link('/api/v1/jobs/' + enc + '/curve', 'curve'), ' · ',
           link('/api/v1/jobs/' + enc + '/hardest', 'hardest')));
    const chart = makeChart(curveCanvas, [
      {label: 'test success %', data: [], yAxisID: 'pct', borderColor: '#2b8a3e',
       backgroundColor: '#2b8a3e'},
      {label: 'mean score', data: [], yAxisID: 'score', borderColor: '#1864ab',
       backgroundColor: '#1864ab'},
      {label: 'optimality gap', data: [], yAxisID: 'score', borderColor: '#d9480f',
       backgroundColor: '#d9480f'},
    ], {
      x: {title: {display: true, text: 'training episodes'}},
      pct: {position: 'left', min: 0, max: 100,
            title: {display: true, text: 'success %'}},
      score: {position: 'right', grid: {drawOnChartArea: false},
              title: {display: true, text: 'score / gap'}},
    });
    const roundsChart = makeChart(roundsCanvas, [
      {label: 'distinct', data: [], yAxisID: 'n', borderColor: '#5f3dc4',
       backgroundColor: '#5f3dc4'},
      {label: 'mean distance', data: [], yAxisID: 'd', borderColor: '#e67700',
       backgroundColor: '#e67700'},
    ], {
      x: {title: {display: true, text: 'round'}},
      n: {position: 'left', beginAtZero: true},
      d: {position: 'right', beginAtZero: true, grid: {drawOnChartArea: false}},
    });

    poll(async () => {
      const [j, curve, hardest] = await Promise.all([
        api('jobs/' + enc), api('jobs/' + enc + '/curve'),
        api('jobs/' + enc + '/hardest')]);
      name.textContent = j.name ? '(' + j.name + ')' : '';
      const t = j.lastTest;
      update(summary, JSON.stringify(j), () => [
        ['state', stateName(j.state)], ['mode', j.mode], ['seed', String(j.seed)],
        ['phase', j.phase],
        ['episodes', num(j.episodes) + '/' + num(j.totalEpisodes)],
        ['ETA', eta(j)],
        ['generation', String(num(j.generation))],
        ['model version', String(num(j.modelVersion))],
        ['test success', successText(t)], ['test score', scoreText(t)],
        ['test gap', gapText(t)],
        ['units', num(j.unitsQueued) + ' queued, ' + num(j.unitsLeased) +
         ' leased, ' + num(j.unitsCompleted) + ' completed'],
        ['wall', fixed(j.wallSeconds, 1) + ' s'],
        ['numerics', j.numericsFingerprint || '-'],
        ['error', j.error || '-'],
      ].flatMap(([k, v]) => [el('dt', {}, k), el('dd', {'data-field': k}, v)]));
      const points = curve.points || [];
      update(curveBody, JSON.stringify(points), () => {
        if (chart) {
          chart.data.labels = points.map((p) => num(p.episodes));
          chart.data.datasets[0].data = points.map((p) => 100 * num(p.successRate));
          chart.data.datasets[1].data = points.map((p) => num(p.meanScore));
          chart.data.datasets[2].data = points.map((p) => num(p.meanGap));
          chart.update();
        }
        curveCanvas.dataset.points = String(points.length);
        return points.map((p) => el('tr', {},
            el('td', {class: 'num'}, String(num(p.episodes))),
            el('td', {class: 'num'}, fixed(p.successRate, 4)),
            el('td', {class: 'num'}, fixed(p.meanScore, 3)),
            el('td', {class: 'num'}, fixed(p.meanGap, 3)),
            el('td', {class: 'num'}, String(num(p.modelVersion)))));
      });
      const rounds = curve.rounds || [];
      if (rounds.length > 0 && roundsChart) {
        roundsBox.hidden = false;
        roundsChart.data.labels = rounds.map((r) => num(r.round));
        roundsChart.data.datasets[0].data = rounds.map((r) => num(r.distinct));
        roundsChart.data.datasets[1].data = rounds.map((r) => num(r.meanDistance));
        roundsChart.update();
      }
      const sc = hardest.scenarios || [];
      update(grids, JSON.stringify(sc.map((s) => [s.text, s.scored])), () =>
        sc.map((s, i) => {
          const card = el('div', {class: 'grid-card', 'data-scenario': s.text});
          // The SVG is the server's drawing (RenderSvg: numbers and
          // workstation letters only, nothing a user named).
          const svg = new DOMParser().parseFromString(s.svg, 'image/svg+xml')
              .documentElement;
          card.append(document.importNode(svg, true));
          card.append(el('div', {class: 'caption'},
              '#' + (i + 1) + ' ' + s.text + ' · fitness ' +
              num(s.scored.fitness) + ' · ' +
              (s.scored.success ? 'solved' : 'failed')));
          return card;
        }));
      if (sc.length === 0) {
        grids.replaceChildren(el('p', {class: 'muted'}, 'No snapshot yet.'));
        grids.dataset.key = '';
      }
      return live(j.state);
    });
  }

  // ---- Workers ----
  function workersPage() {
    document.title = 'SCoE Lab: workers';
    const body = el('tbody');
    main.replaceChildren(el('h1', {}, 'Workers'),
        el('table', {id: 'workers'},
           el('thead', {}, el('tr', {}, ...['worker', 'name', 'role',
             'numerics', 'leases held', 'last seen', 'connected'].map(
               (h) => el('th', {}, h)))),
           body));
    poll(async () => {
      const ws = (await api('workers')).workers || [];
      update(body, JSON.stringify(ws.map((w) => [w, Math.round(
                 num(w.lastSeenSecondsAgo))])), () => ws.map((w) =>
        el('tr', {'data-worker': w.workerId},
           el('td', {}, w.workerId), el('td', {}, w.name),
           el('td', {'data-field': 'role'},
              (w.role || '').replace('ROLE_', '').toLowerCase()),
           el('td', {}, w.numericsFingerprint || '-'),
           el('td', {class: 'num'}, String(num(w.leasesHeld))),
           el('td', {class: 'num'}, fixed(w.lastSeenSecondsAgo, 0) + ' s ago'),
           el('td', {}, w.connected ? 'yes' : 'no'))));
      return true;
    });
  }

  // ---- Sweeps ----
  function sweepsPage() {
    document.title = 'SCoE Lab: sweeps';
    const box = el('div', {id: 'sweeps'});
    main.replaceChildren(el('h1', {}, 'Sweeps'), box);
    poll(async () => {
      const sweeps = (await api('sweeps')).sweeps || [];
      update(box, JSON.stringify(sweeps), () => {
        if (sweeps.length === 0) {
          return [el('p', {class: 'muted'}, 'No sweeps: scoe sweep submit ...')];
        }
        return sweeps.map((s) => {
          const rec = s.sweep || {};
          const byId = new Map((s.jobs || []).map((j) => [j.jobId, j]));
          return el('section', {'data-sweep': rec.sweepId},
            el('h2', {}, el('span', {class: 'sweep-name'},
                            (rec.spec && rec.spec.name) || '(unnamed)'),
               ' ', el('span', {class: 'muted'}, rec.sweepId)),
            el('table', {},
               el('thead', {}, el('tr', {}, ...['arm', 'job', 'state',
                 'progress', 'test success', 'score', 'gap'].map(
                   (h) => el('th', {}, h)))),
               el('tbody', {}, ...(rec.jobs || []).map((a) => {
                 const j = byId.get(a.jobId) || {};
                 return el('tr', {},
                    el('td', {}, a.label),
                    el('td', {}, link('/jobs/' + encodeURIComponent(a.jobId), a.jobId)),
                    stateCell(j),
                    el('td', {class: 'num'},
                       num(j.episodes) + '/' + num(j.totalEpisodes)),
                    el('td', {class: 'num'}, successText(j.lastTest)),
                    el('td', {class: 'num'}, scoreText(j.lastTest)),
                    el('td', {class: 'num'}, gapText(j.lastTest)));
               }))));
        });
      });
      return sweeps.some((s) => (s.jobs || []).some((j) => live(j.state)));
    });
  }

  const path = location.pathname;
  if (path === '/' || path === '/jobs') jobsPage();
  else if (path.startsWith('/jobs/')) jobPage(decodeURIComponent(path.slice(6)));
  else if (path === '/workers') workersPage();
  else if (path === '/sweeps') sweepsPage();
  else main.replaceChildren(el('p', {class: 'error'}, 'No such page.'));
})();
