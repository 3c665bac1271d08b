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

  // ---- Grids: the server's RenderSvg drawing, marked up in place ----
  const SVG_NS = 'http://www.w3.org/2000/svg';
  // The server's SVG (RenderSvg: numbers and workstation letters only,
  // nothing a user named) as a node of this document.
  function svgNode(text) {
    const svg = new DOMParser().parseFromString(text, 'image/svg+xml')
        .documentElement;
    return document.importNode(svg, true);
  }
  function svgEl(tag, attrs) {
    const e = document.createElementNS(SVG_NS, tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, String(v));
    return e;
  }
  // Pixel centre of cell index `c` (x * cols + y) of a RenderSvg grid.
  function centre(svg, c) {
    const cols = Number(svg.dataset.cols);
    const px = Number(svg.getAttribute('width')) / cols;
    return [(c % cols) * px + px / 2, Math.floor(c / cols) * px + px / 2, px];
  }
  function cellText(svg, c) {
    const cols = Number(svg.dataset.cols);
    return '(' + Math.floor(c / cols) + ',' + (c % cols) + ')';
  }
  // Draws `cells` (a path of cell indices) on `svg` up to index `upto` as a
  // line with a dot per visited cell, outlines `loopCells` in red, and puts
  // the agent's mark (RenderSvg's circle.agent-mark) on cells[upto].
  function drawPath(svg, path, upto, colour) {
    let layer = svg.querySelector('g.path-layer');
    if (!layer) {
      layer = svgEl('g', {class: 'path-layer'});
      svg.append(layer);
    }
    layer.replaceChildren();
    const cells = path.cells || [];
    if (cells.length === 0) return;
    const k = Math.max(0, Math.min(upto, cells.length - 1));
    for (const c of (path.loopCells || [])) {
      const [cx, cy, px] = centre(svg, c);
      layer.append(svgEl('rect', {class: 'loop-cell', x: cx - px / 2 + 2,
        y: cy - px / 2 + 2, width: px - 4, height: px - 4, fill: 'none',
        stroke: '#c92a2a', 'stroke-width': 3}));
    }
    const pts = cells.slice(0, k + 1).map((c) => centre(svg, c));
    layer.append(svgEl('polyline', {class: 'path-line',
      points: pts.map((p) => p[0] + ',' + p[1]).join(' '), fill: 'none',
      stroke: colour, 'stroke-width': 2, 'stroke-opacity': 0.7}));
    for (const [cx, cy, px] of pts) {
      layer.append(svgEl('circle', {class: 'path-dot', cx: cx, cy: cy,
                                    r: px / 8, fill: colour}));
    }
    const mark = svg.querySelector('circle.agent-mark');
    if (mark) {
      const [cx, cy] = pts[pts.length - 1];
      mark.setAttribute('cx', String(cx));
      mark.setAttribute('cy', String(cy));
      svg.append(mark);  // on top of the path
    }
    svg.dataset.step = String(k);
    svg.dataset.agentCell = String(cells[k]);
  }
  const ACTIONS = ['N', 'E', 'S', 'W', 'P', 'D'];

  // The path view: the agent's greedy path beside the optimal plan, stepped
  // together with buttons or a slider.
  function pathView(box, ep) {
    const greedy = ep.greedy || {}, plan = ep.plan || {};
    const gSvg = svgNode(ep.svg), pSvg = svgNode(ep.svg);
    gSvg.id = 'greedy-grid';
    pSvg.id = 'plan-grid';
    const last = Math.max((greedy.cells || []).length,
                          (plan.cells || []).length) - 1;
    const slider = el('input', {type: 'range', id: 'step-slider', min: '0',
                                max: String(Math.max(last, 0)), value: '0'});
    const label = el('span', {id: 'step-label'});
    const gInfo = el('div', {class: 'caption', id: 'greedy-info'});
    const pInfo = el('div', {class: 'caption', id: 'plan-info'});
    function stepText(p, k) {
      const cells = p.cells || [];
      if (cells.length === 0) return '-';
      const i = Math.min(k, cells.length - 1);
      const act = i > 0 ? ACTIONS[num(p.actions[i - 1])] + ' (' +
          num(p.rewards[i - 1]) + ')' : 'start';
      return 'step ' + i + ' of ' + (cells.length - 1) + ': ' + act + ' at ' +
          cellText(gSvg, cells[i]) +
          (p.looped && i >= num(p.loopStart) ? ' · in the loop' : '');
    }
    function show(k) {
      k = Math.max(0, Math.min(k, last));
      slider.value = String(k);
      label.textContent = 'step ' + k + ' / ' + last;
      drawPath(gSvg, greedy, k, '#d9480f');
      drawPath(pSvg, plan, k, '#2b8a3e');
      gInfo.textContent = stepText(greedy, k);
      pInfo.textContent = ep.planFound ? stepText(plan, k) : 'no plan fits';
    }
    slider.addEventListener('input', () => show(Number(slider.value)));
    const prev = el('button', {type: 'button', id: 'step-prev'}, '◀ prev');
    const next = el('button', {type: 'button', id: 'step-next'}, 'next ▶');
    const end = el('button', {type: 'button', id: 'step-end'}, 'end');
    prev.addEventListener('click', () => show(Number(slider.value) - 1));
    next.addEventListener('click', () => show(Number(slider.value) + 1));
    end.addEventListener('click', () => show(last));
    const loopText = greedy.looped
        ? 'loops from step ' + num(greedy.loopStart) + ' over ' +
          (greedy.loopCells || []).map((c) => cellText(gSvg, c)).join(' ')
        : (greedy.success ? 'solves it' : 'runs out of steps');
    box.replaceChildren(
        el('h2', {}, 'Scenario ' + ep.scenarioId + ' (' + ep.text + '), model ' +
           num(ep.modelVersion)),
        el('div', {class: 'controls'}, prev, slider, next, end, ' ', label),
        el('div', {class: 'grids'},
           el('div', {class: 'grid-card', id: 'greedy-card'},
              el('div', {}, 'agent (greedy): score ' + num(greedy.score) +
                 ', ' + loopText), gSvg, gInfo),
           el('div', {class: 'grid-card', id: 'plan-card'},
              el('div', {}, ep.planFound ? 'optimal plan (solver): score ' +
                 num(ep.optimum) + ', regret ' +
                 (num(ep.optimum) - num(greedy.score)) : 'no plan'),
              pSvg, pInfo)));
    box.hidden = false;
    show(0);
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
    const popInfo = el('p', {class: 'muted', id: 'population-info'});
    const popGrids = el('div', {class: 'grids', id: 'population'});
    const pathBox = el('section', {id: 'path-view', hidden: ''});
    const partnerNote = el('p', {class: 'muted', id: 'partner'});
    const enc = encodeURIComponent(id);
    main.replaceChildren(
        el('h1', {}, 'Job ' + id + ' ', name),
        summary,
        el('h2', {}, 'Test curve (success %, mean score and optimality gap vs ' +
           'episodes; with eval.certify_every, whole-space and sealed-half ' +
           'success at each certification)'),
        el('div', {class: 'chart-box'}, curveCanvas),
        partnerNote,
        el('h2', {}, 'GA rounds (distinct scenarios, mean distance)'),
        roundsBox,
        el('h2', {}, 'Curve points'),
        el('table', {id: 'curve'},
           el('thead', {}, el('tr', {}, ...['episodes', 'success_rate',
             'mean_score', 'mean_gap', 'model_version', 'whole_space_success',
             'sealed_success', 'members_failing'].map((h) => el('th', {}, h)))),
           curveBody),
        el('h2', {}, 'Population now (click a scenario: its greedy path)'),
        popInfo, popGrids, pathBox,
        el('h2', {}, 'Hardest test scenarios (last snapshot)'),
        grids,
        el('p', {}, link('/jobs/' + enc + '/atlas', 'Failure atlas'),
           ' (from the latest certification, eval.certify_every)'),
        el('p', {class: 'muted'}, 'API: ',
           link('/api/v1/jobs/' + enc, 'status'), ' · ',
           link('/api/v1/jobs/' + enc + '/curve', 'curve'), ' · ',
           link('/api/v1/jobs/' + enc + '/hardest', 'hardest'), ' · ',
           link('/api/v1/jobs/' + enc + '/population', 'population'), ' · ',
           link('/api/v1/jobs/' + enc + '/certify', 'certify')));
    async function openEpisode(sid) {
      try {
        pathBox.replaceChildren(el('p', {class: 'muted'}, 'Playing…'));
        pathBox.hidden = false;
        pathView(pathBox, await api('jobs/' + enc + '/episode?scenario=' +
                                    encodeURIComponent(sid)));
        pathBox.scrollIntoView();
      } catch (e) {
        pathBox.replaceChildren(el('p', {class: 'error'}, String(e.message || e)));
      }
    }
    let popKey = null;
    const chart = makeChart(curveCanvas, [
      {label: 'test success %', data: [], yAxisID: 'pct', borderColor: '#2b8a3e',
       backgroundColor: '#2b8a3e'},
      {label: 'mean score', data: [], yAxisID: 'score', borderColor: '#1864ab',
       backgroundColor: '#1864ab'},
      {label: 'optimality gap', data: [], yAxisID: 'score', borderColor: '#d9480f',
       backgroundColor: '#d9480f'},
      {label: 'random partner success %', data: [], yAxisID: 'pct',
       borderColor: '#868e96', backgroundColor: '#868e96', borderDash: [6, 4],
       hidden: true},
      // Certify during training: only the certified snapshots have a value;
      // the line spans the others.
      {label: 'whole-space success %', data: [], yAxisID: 'pct',
       borderColor: '#0b7285', backgroundColor: '#0b7285', spanGaps: true,
       hidden: true},
      {label: 'sealed-half success %', data: [], yAxisID: 'pct',
       borderColor: '#c2255c', backgroundColor: '#c2255c', spanGaps: true,
       borderDash: [2, 3], hidden: true},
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
      partnerNote.replaceChildren(...(curve.partnerJobId ? [
        'Dashed: the random partner ',
        link('/jobs/' + encodeURIComponent(curve.partnerJobId),
             curve.partnerJobId),
        ' (' + curve.partnerLabel + '), ' +
            (curve.partnerPoints || []).length + ' points'] : []));
      update(curveBody, JSON.stringify([points, curve.partnerPoints]), () => {
        if (chart) {
          chart.data.labels = points.map((p) => num(p.episodes));
          chart.data.datasets[0].data = points.map((p) => 100 * num(p.successRate));
          chart.data.datasets[1].data = points.map((p) => num(p.meanScore));
          chart.data.datasets[2].data = points.map((p) => num(p.meanGap));
          // The partner's success at the same episode counts (its snapshots
          // follow the same schedule); missing points are gaps.
          const at = new Map((curve.partnerPoints || []).map(
              (q) => [num(q.episodes), 100 * num(q.successRate)]));
          chart.data.datasets[3].data = points.map((p) =>
              at.has(num(p.episodes)) ? at.get(num(p.episodes)) : null);
          chart.data.datasets[3].hidden = !curve.partnerJobId;
          const pct = (p, f) => (p[f] === undefined ? null : 100 * num(p[f]));
          chart.data.datasets[4].data =
              points.map((p) => pct(p, 'wholeSpaceSuccessRate'));
          chart.data.datasets[5].data =
              points.map((p) => pct(p, 'sealedSuccessRate'));
          chart.data.datasets[4].hidden =
              !points.some((p) => p.wholeSpaceSuccessRate !== undefined);
          chart.data.datasets[5].hidden =
              !points.some((p) => p.sealedSuccessRate !== undefined);
          chart.update();
        }
        curveCanvas.dataset.points = String(points.length);
        curveCanvas.dataset.partnerPoints =
            String((curve.partnerPoints || []).length);
        curveCanvas.dataset.certifiedPoints = String(
            points.filter((p) => p.wholeSpaceSuccessRate !== undefined).length);
        curveCanvas.dataset.sealedPoints = String(
            points.filter((p) => p.sealedSuccessRate !== undefined).length);
        return points.map((p) => el('tr', {},
            el('td', {class: 'num'}, String(num(p.episodes))),
            el('td', {class: 'num'}, fixed(p.successRate, 4)),
            el('td', {class: 'num'}, fixed(p.meanScore, 3)),
            el('td', {class: 'num'}, fixed(p.meanGap, 3)),
            el('td', {class: 'num'}, String(num(p.modelVersion))),
            el('td', {class: 'num'}, p.wholeSpaceSuccessRate === undefined ?
               '' : fixed(p.wholeSpaceSuccessRate, 4)),
            el('td', {class: 'num'}, p.sealedSuccessRate === undefined ?
               '' : fixed(p.sealedSuccessRate, 4)),
            el('td', {class: 'num'}, p.membersFailing === undefined ?
               '' : String(num(p.membersFailing)))));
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
          card.append(svgNode(s.svg));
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
      // The population changes with the GA's generations and its scores with
      // the model: asked for again only when one of them moved.
      const key = [j.modelVersion, j.generation, j.state].join('/');
      if (key !== popKey) {
        popKey = key;
        const pop = await api('jobs/' + enc + '/population');
        const ms = pop.members || [];
        popInfo.textContent = pop.kind
            ? pop.kind + ': ' + num(pop.total) + ' scenarios' +
              (num(pop.total) > ms.length ? ' (first ' + ms.length + ' shown)'
                                          : '') +
              ', scored against model ' + num(pop.modelVersion) +
              '; ' + pop.fitnessName + ', greedy score, optimum, regret'
            : 'No population (random mode).';
        update(popGrids, JSON.stringify(ms.map((m) => [m.id, m.fitness,
                                                   m.score])), () =>
          ms.map((m) => {
            const card = el('button', {type: 'button',
              class: 'grid-card pick', 'data-scenario-id': String(m.id),
              'data-scenario': m.text});
            card.append(svgNode(m.svg));
            card.append(el('div', {class: 'caption'},
                'id ' + m.id + ' · ' + pop.fitnessName + ' ' +
                +num(m.fitness).toFixed(3) + ' · score ' + num(m.score) +
                ' · optimum ' + (m.hasPlan ? num(m.optimum) : '-') +
                ' · regret ' + (m.hasPlan ? num(m.regret) : '-')));
            card.addEventListener('click', () => openEpisode(m.id));
            return card;
          }));
      }
      return live(j.state);
    });
  }

  // ---- The failure atlas of a job's latest certification ----
  function atlasPage(id) {
    document.title = 'SCoE Lab: failure atlas of ' + id;
    const enc = encodeURIComponent(id);
    const summary = el('dl', {class: 'summary', id: 'atlas-summary'});
    const heat = el('div', {class: 'grid-card', id: 'heatmap'});
    const groups = el('div', {id: 'atlas-groups'});
    main.replaceChildren(
        el('h1', {}, 'Failure atlas: job ', link('/jobs/' + enc, id)),
        summary,
        el('h2', {}, 'Obstacle cells over the failed scenarios'), heat,
        el('h2', {}, 'The worst failures, grouped by where the loop happens'),
        groups,
        el('p', {class: 'muted'}, 'API: ',
           link('/api/v1/jobs/' + enc + '/certify', 'certify')));
    poll(async () => {
      const [j, c] = await Promise.all([api('jobs/' + enc),
                                        api('jobs/' + enc + '/certify')]);
      if (!c.certified) {
        summary.replaceChildren(el('dt', {}, 'certify'),
            el('dd', {'data-field': 'failed'}, 'no certification yet ' +
               '(the job certifies with eval.certify_every)'));
        summary.dataset.key = '';
        return live(j.state);
      }
      const r = c.report, a = r.atlas || {};
      update(summary, JSON.stringify([r.modelVersion, r.failed]), () => [
        ['model', 'version ' + num(r.modelVersion) + ' (' +
         num(r.modelEpisodes) + ' episodes)'],
        ['scenarios', String(num(r.scenarios))],
        ['failed', String(num(r.failed))],
        ['success', (100 * num(r.successRate)).toFixed(2) + '%'],
        ['mean score', fixed(r.score && r.score.mean, 2)],
        ['mean gap', fixed(r.gap && r.gap.mean, 2)],
        ['loop cuts', String(num(r.loopCuts))],
      ].flatMap(([k, v]) => [el('dt', {}, k), el('dd', {'data-field': k}, v)]));
      update(heat, JSON.stringify([r.modelVersion, a.obstacleCounts]), () => {
        const svg = svgNode(c.blankSvg);
        svg.id = 'heat-svg';
        const counts = (a.obstacleCounts || []).map(num);
        const most = Math.max(1, ...counts);
        for (const rect of svg.querySelectorAll('rect.cell')) {
          const cell = Number(rect.dataset.x) * Number(svg.dataset.cols) +
              Number(rect.dataset.y);
          const n = counts[cell] || 0;
          rect.dataset.count = String(n);
          if (rect.classList.contains('ws')) continue;
          // White (none) to dark red (the most): obstacles of failures.
          const t = n / most;
          const g = Math.round(255 * (1 - t)), b = Math.round(255 * (1 - t));
          rect.setAttribute('fill', 'rgb(255,' + g + ',' + b + ')');
          const title = svgEl('title', {});
          title.textContent = cellText(svg, cell) + ': ' + n;
          rect.append(title);
        }
        return [svg, el('div', {class: 'caption'}, 'an obstacle there in ' +
            'how many of the ' + num(a.failed) + ' failed scenarios (darkest: ' +
            most + ')')];
      });
      const worst = a.worst || [];
      update(groups, JSON.stringify([r.modelVersion, worst.length]), () => {
        const byKey = new Map();
        worst.forEach((f, i) => {
          const k = f.loopKey || 'no loop';
          if (!byKey.has(k)) byKey.set(k, []);
          byKey.get(k).push([f, c.svgs[i]]);
        });
        const sorted = [...byKey.entries()].sort((x, y) => y[1].length -
                                                 x[1].length);
        return sorted.map(([k, list]) => el('section',
            {class: 'atlas-group', 'data-loop': k},
            el('h3', {}, (k === 'no loop' ? 'no loop' : 'loop over ' +
               k.split(';').map((xy) => '(' + xy + ')').join(' ')) + ': ' +
               list.length + ' scenario' + (list.length > 1 ? 's' : '')),
            el('div', {class: 'grids'}, ...list.map(([f, text]) => {
              const s = f.scenario || {};
              const card = el('div', {class: 'grid-card atlas-card',
                                      'data-scenario': s.scenario});
              const svg = svgNode(text);
              card.append(svg);
              drawPath(svg, {cells: f.path, loopCells: f.loopCells},
                       (f.path || []).length, '#d9480f');
              card.append(el('div', {class: 'caption'}, 'id ' + num(s.id) +
                  ' · rank ' + num(s.rank) + ' · score ' + num(s.score) +
                  ' · optimum ' + (s.hasPlan ? num(s.optimum) : '-') +
                  (f.looped ? ' · loops from step ' + num(f.loopStart) : '')));
              return card;
            }))));
      });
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
  else if (path.startsWith('/jobs/') && path.endsWith('/atlas')) {
    atlasPage(decodeURIComponent(path.slice(6, -'/atlas'.length)));
  } else if (path.startsWith('/jobs/')) {
    jobPage(decodeURIComponent(path.slice(6)));
  }
  else if (path === '/workers') workersPage();
  else if (path === '/sweeps') sweepsPage();
  else main.replaceChildren(el('p', {class: 'error'}, 'No such page.'));
})();
