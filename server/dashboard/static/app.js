// The dashboard's pages: job list, job detail, workers (a hash router over the JSON API of
// server/dashboard/dashboard.h). No framework: DOM building with a tiny helper.
'use strict';

const FINAL = new Set(['SUCCEEDED', 'FAILED', 'CANCELLED']);
let me = { name: '', role: 'admin', tokens_required: false };
let timer = null;
// Bumped by every route change: a page's poll whose answer arrives after the user moved on must
// neither draw over the new page nor reschedule (it would cancel the new page's own timer).
let generation = 0;

function el(tag, attrs = {}, ...children) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k.startsWith('on')) e.addEventListener(k.slice(2), v);
    else if (v !== undefined && v !== null && v !== false) e.setAttribute(k, v === true ? '' : v);
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined) continue;
    e.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return e;
}

async function api(path, options = {}) {
  // POSTs carry the session's CSRF token (GET /api/whoami), which the server requires.
  const o = Object.assign({ credentials: 'same-origin' }, options);
  if (o.method === 'POST') o.headers = Object.assign({ 'X-Gonio-Csrf': me.csrf || '' }, o.headers || {});
  const r = await fetch(path, o);
  let body = null;
  try { body = await r.json(); } catch (e) { body = { code: 'UNKNOWN', message: `HTTP ${r.status}` }; }
  if (!r.ok) {
    if (r.status === 401) { location.reload(); }
    const err = new Error(`${body.code}: ${body.message}`);
    err.code = body.code;
    throw err;
  }
  return body;
}

function toast(text) {
  const t = document.getElementById('toast');
  t.textContent = text;
  clearTimeout(toast.t);
  toast.t = setTimeout(() => { t.textContent = ''; }, 8000);
}

function fmtEta(s) {
  if (s === undefined || s < 0) return '—';
  if (s < 60) return `${Math.round(s)} s`;
  if (s < 3600) return `${Math.floor(s / 60)} min ${Math.round(s % 60)} s`;
  return `${Math.floor(s / 3600)} h ${Math.round((s % 3600) / 60)} min`;
}
function fmtTime(ms) {
  const n = Number(ms);
  return n > 0 ? new Date(n).toLocaleString() : '—';
}
function percent(j) {
  return j.tasks_total > 0 ? Math.floor((100 * j.tasks_done) / j.tasks_total) : 0;
}

function progressBar(j) {
  const p = percent(j);
  const bar = el('div', { class: `bar ${j.state}${p >= 55 ? ' full' : ''}`, role: 'progressbar', 'aria-valuemin': 0,
                          'aria-valuemax': 100, 'aria-valuenow': p, 'data-job': j.job_id,
                          'aria-label': `progress of ${j.job_id}` },
                 el('span'), el('em', {}, `${p}% (${j.tasks_done}/${j.tasks_total})`));
  bar.firstChild.style.width = `${p}%`;
  return bar;
}

function mayChange(owner) {
  return me.role === 'admin' || (me.role === 'client' && owner === me.name);
}

function schedule(fn, ms) {
  clearTimeout(timer);
  timer = setTimeout(fn, ms);
}

// ---- job list ------------------------------------------------------------------------------
async function showJobs(main) {
  main.replaceChildren(el('h1', {}, 'Jobs'), el('p', { class: 'muted' }, 'Loading…'));
  const table = el('table', { class: 'jobs' });
  const head = el('thead', {}, el('tr', {}, ['Job', 'Material', 'Owner', 'State', 'Progress',
                                             'ETA', 'Created'].map((h) => el('th', { scope: 'col' }, h))));
  const tbody = el('tbody');
  table.append(head, tbody);
  const sweepList = el('ul', { class: 'sweeps', id: 'sweeps' });
  let first = true;
  const gen = generation;
  // Pages of 100, newest first (the API is paged, issue 27); `tokens` are the pages seen so far.
  const tokens = [''];
  let page = 0;
  const nav = el('p', { class: 'pages' });
  const go = (d) => { page += d; first = true; tick(); };
  const tick = async () => {
    if (gen !== generation) return;
    try {
      const t = tokens[page];
      const r = await api(`/api/jobs?order=newest&limit=100${t ? `&page_token=${encodeURIComponent(t)}` : ''}`);
      if (gen !== generation) return;
      const jobs = r.jobs || [];
      if (r.next_page_token) tokens[page + 1] = r.next_page_token;
      nav.replaceChildren(
        el('button', { id: 'newer', disabled: page === 0, onclick: () => go(-1) }, '← Newer'), ' ',
        el('button', { id: 'older', disabled: !r.next_page_token, onclick: () => go(1) }, 'Older →'));
      tbody.replaceChildren(...jobs.map((j) => el('tr', { 'data-job': j.job_id },
        el('td', {}, el('a', { href: `#/job/${j.job_id}` }, j.job_id)),
        el('td', {}, j.material_name,
           j.sweep_id ? el('span', { class: 'muted', 'data-sweep': j.sweep_id }, ` · sweep ${j.sweep_id}`) : ''),
        el('td', {}, j.owner || '—'),
        el('td', { class: `state ${j.state}` }, j.state),
        el('td', {}, progressBar(j)),
        el('td', { class: 'num' }, fmtEta(j.eta_seconds)),
        el('td', {}, fmtTime(j.created_unix_ms)))));
      // The sweeps on this page (issue 29): one progress bar over all their jobs' tasks.
      const sweeps = new Map();
      for (const j of jobs) {
        if (!j.sweep_id) continue;
        const s = sweeps.get(j.sweep_id) || { job_id: j.sweep_id, jobs: 0, tasks_done: 0,
                                              tasks_total: 0, state: 'SUCCEEDED' };
        s.jobs += 1;
        s.tasks_done += j.tasks_done || 0;
        s.tasks_total += j.tasks_total || 0;
        if (!FINAL.has(j.state)) s.state = 'RUNNING';
        else if (j.state !== 'SUCCEEDED' && s.state === 'SUCCEEDED') s.state = j.state;
        sweeps.set(j.sweep_id, s);
      }
      sweepList.replaceChildren(...[...sweeps.values()].map((s) => el('li', { 'data-sweep': s.job_id },
        `sweep ${s.job_id}: ${s.jobs} jobs, `, el('span', { class: `state ${s.state}` }, s.state), ' ',
        progressBar(s))));
      if (first) {
        main.replaceChildren(el('h1', {}, 'Jobs'), sweepList,
                             jobs.length ? el('div', { class: 'scroll' }, table)
                                         : el('p', {}, 'No jobs yet: gonio submit MATERIAL'),
                             nav);
        first = false;
      }
    } catch (e) { toast(e.message); }
    schedule(tick, 1000);
  };
  tick();
}

// ---- workers -------------------------------------------------------------------------------
async function showWorkers(main) {
  main.replaceChildren(el('h1', {}, 'Workers'));
  const tbody = el('tbody');
  main.append(el('div', { class: 'scroll' }, el('table', {}, el('thead', {}, el('tr', {},
    ['Name', 'Id', 'Threads', 'Last seen', 'Current task', 'Completed'].map((h) => el('th', { scope: 'col' }, h)))), tbody)));
  const gen = generation;
  const tick = async () => {
    if (gen !== generation) return;
    try {
      const r = await api('/api/workers');
      if (gen !== generation) return;
      tbody.replaceChildren(...(r.workers || []).map((w) => el('tr', {},
        el('td', {}, w.name), el('td', {}, w.worker_id), el('td', { class: 'num' }, w.threads),
        el('td', {}, fmtTime(w.last_seen_unix_ms)),
        el('td', {}, w.busy ? el('a', { href: `#/job/${w.current_job_id}` },
                                 `${w.current_job_id} #${w.current_task_index}`) : 'idle'),
        el('td', { class: 'num' }, w.tasks_completed))));
    } catch (e) { toast(e.message); }
    schedule(tick, 2000);
  };
  tick();
}

// The sampling plan as `field: value` lines, a list on one line and incident directions as
// "theta at phi" (JSON with one number per line ran over a page).
function planText(plan) {
  const lines = [];
  const value = (v) => {
    if (Array.isArray(v)) {
      if (v.length && v.every((x) => x && typeof x === 'object' && 'theta_deg' in x)) {
        const phis = new Set(v.map((x) => x.phi_deg ?? 0));
        if (phis.size === 1) return `θ ${v.map((x) => x.theta_deg ?? 0).join(', ')}° at φ ${[...phis][0]}°`;
        return v.map((x) => `(${x.theta_deg ?? 0}°, ${x.phi_deg ?? 0}°)`).join(' ');
      }
      if (v.every((x) => typeof x !== 'object')) return v.join(', ');
      return null;
    }
    return typeof v === 'object' && v !== null ? null : String(v);
  };
  const walk = (o, prefix) => {
    for (const [k, v] of Object.entries(o || {})) {
      const name = prefix ? `${prefix}.${k}` : k;
      const text = value(v);
      if (text !== null) lines.push(`${name}: ${text}`);
      else if (Array.isArray(v)) v.forEach((x, i) => walk(x, `${name}[${i}]`));
      else walk(v, name);
    }
  };
  walk(plan, '');
  return lines.join('\n');
}

// ---- job detail ----------------------------------------------------------------------------
async function showJob(main, id) {
  main.replaceChildren(el('h1', {}, `Job ${id}`), el('p', { class: 'muted' }, 'Loading…'));
  let viewerShown = false;
  const summary = el('div');
  const tasks = el('tbody', { id: 'tasks' });
  const actions = el('div', { class: 'actions' });
  const mat = el('pre', { id: 'material', tabindex: 0, 'aria-label': 'material' });
  const plan = el('pre', { id: 'plan', tabindex: 0, 'aria-label': 'sampling plan' });
  const viewerBox = el('section', { id: 'viewer-section', 'aria-label': 'BRDF viewer' });
  let built = false;
  const act = async (what) => {
    try {
      await api(`/api/jobs/${id}/${what}`, { method: 'POST' });
      toast(`${what}: done`);
      tick();
    } catch (e) { toast(`${what}: ${e.message}`); document.getElementById('action-error').textContent = e.message; }
  };
  const gen = generation;
  const tick = async () => {
    if (gen !== generation) return;
    let d;
    try { d = await api(`/api/jobs/${id}`); } catch (e) {
      if (gen !== generation) return;
      main.replaceChildren(el('h1', {}, `Job ${id}`), el('p', { class: 'error', role: 'alert' }, e.message));
      return;
    }
    if (gen !== generation) return;
    const s = d.status;
    const canChange = mayChange(s.owner);
    const why = canChange ? null : 'only its owner or an admin may';
    summary.replaceChildren(...[el('p', {},
      el('span', { class: `state ${s.state}`, id: 'job-state' }, s.state), ' · ',
      `${s.material_name} · owner ${s.owner || '—'} · `, progressBar(s),
      ` ETA ${fmtEta(s.eta_seconds)}`),
      s.error ? el('p', { class: 'error' }, s.error) : null].filter((x) => x));
    actions.replaceChildren(...[
      el('button', { id: 'cancel', disabled: FINAL.has(s.state) || !canChange, title: why,
                     onclick: () => act('cancel') }, 'Cancel job'), ' ',
      el('button', { id: 'retry', disabled: !(s.state === 'FAILED' || s.state === 'CANCELLED') || !canChange,
                     title: why, onclick: () => act('retry') }, 'Retry job'), ' ',
      el('span', { id: 'action-error', class: 'error', role: 'alert' }),
      canChange ? null : el('span', { class: 'muted' }, ` (${why} cancel or retry)`)].filter((x) => x));
    mat.textContent = d.material_text;
    plan.textContent = planText(d.plan);
    tasks.replaceChildren(...(d.tasks || []).map((t) => el('tr', {},
      el('td', { class: 'num' }, t.index),
      el('td', { class: 'num' }, `${t.incident.theta_deg}°, ${t.incident.phi_deg}°`),
      el('td', { class: `state ${t.state}` }, t.state),
      el('td', { class: 'num' }, t.attempts),
      el('td', {}, t.worker_id || '—'),
      el('td', {}, t.done_unix_ms > 0 ? fmtTime(t.done_unix_ms) : (t.leased_unix_ms > 0 ? `since ${fmtTime(t.leased_unix_ms)}` : '—')),
      // The attempt log (TaskInfo.attempt_log, from JobStore::JobLogs): worker, outcome, message.
      el('td', {}, (t.attempt_log || []).length
        ? t.attempt_log.map((a) => el('div', {},
            `#${a.attempt} ${a.worker_name || a.worker_id} ${String(a.outcome).replace('ATTEMPT_', '').toLowerCase()}` +
            (a.message ? `: ${a.message}` : '')))
        : (t.last_error || '')))));
    if (!built) {
      main.replaceChildren(el('h1', {}, `Job ${id}`), summary, actions,
        viewerBox,
        el('div', { class: 'grid2' },
           el('section', {}, el('h2', {}, 'Material'), mat),
           el('section', {}, el('h2', {}, 'Sampling plan'), plan)),
        el('h2', {}, 'Tasks'),
        el('div', { class: 'scroll' }, el('table', {}, el('thead', {}, el('tr', {},
          ['#', 'Incident θ, φ', 'State', 'Attempts', 'Worker', 'Time', 'Last error / attempts']
            .map((h) => el('th', { scope: 'col' }, h)))), tasks)));
      built = true;
    }
    if (s.state === 'SUCCEEDED' && !viewerShown) {
      viewerShown = true;
      window.GonioViewer.mount(viewerBox, id, toast);
    }
    if (!FINAL.has(s.state)) schedule(tick, 1500);
  };
  tick();
}

async function route() {
  ++generation;
  clearTimeout(timer);
  if (window.GonioViewer) window.GonioViewer.unmount();
  const main = document.getElementById('main');
  const h = location.hash || '#/jobs';
  let m;
  if ((m = h.match(/^#\/job\/([A-Za-z0-9_-]+)$/))) return showJob(main, m[1]);
  if (h.startsWith('#/workers')) return showWorkers(main);
  return showJobs(main);
}

window.addEventListener('hashchange', route);
(async () => {
  try {
    me = await api('/api/whoami');
    window.gonioCsrf = me.csrf;
    document.getElementById('whoami').textContent =
      me.tokens_required ? `${me.name} (${me.role})` : 'no tokens: everyone is admin';
    if (!me.tokens_required) document.getElementById('logout').hidden = true;
  } catch (e) { toast(e.message); }
  route();
})();
