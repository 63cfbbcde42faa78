// Drives Debian's chromium headless (puppeteer-core) through the dashboard for
// tests/dashboard/dashboard_test.cpp. Usage:
//   node e2e.js watch  URL TOKEN JOB SHOTS_DIR GO_FILE
//                                                log in, print "WATCHING" once JOB's bar shows,
//                                                watch it reach 100% without a reload, print
//                                                "FINISHED" and wait for GO_FILE to exist (the
//                                                test stops its load then), open the job, time
//                                                the viewer, check the lobe's lit shading, hover
//                                                its brightest visible point
//   node e2e.js sweep  URL TOKEN SWEEP JOBS SHOTS_DIR
//                                                log in, print "WATCHING" once SWEEP's line
//                                                shows (issue 29), watch its one bar over its
//                                                JOBS jobs reach 100% and SUCCEEDED without a
//                                                reload; each job's row names the sweep
//   node e2e.js roles  URL CLIENT_TOKEN ADMIN_TOKEN JOB SHOTS_DIR
//                                                another client cannot see or cancel JOB (issue
//                                                27), an admin can; no token gets the login page
// Prints one line "RESULT {json}" on success; exits non-zero with the reason otherwise.
'use strict';
const puppeteer = require('puppeteer-core');
const path = require('path');

const TIMEOUT = 240000;  // a loaded 2-core CI machine: generous waits

function chromiumPath() {
  for (const p of [process.env.GONIO_CHROMIUM, '/usr/bin/chromium', '/usr/bin/chromium-browser']) {
    if (p && require('fs').existsSync(p)) return p;
  }
  throw new Error('no chromium (apt-get install chromium)');
}

async function launch() {
  return puppeteer.launch({
    executablePath: chromiumPath(),
    headless: true,
    protocolTimeout: TIMEOUT,
    args: ['--no-sandbox', '--disable-dev-shm-usage', '--use-angle=swiftshader', '--use-gl=angle',
           '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist', '--no-first-run',
           '--disable-extensions', '--window-size=1280,720'],
    defaultViewport: { width: 1280, height: 720 },
  });
}

async function login(page, url, token) {
  await page.goto(url, { waitUntil: 'load', timeout: TIMEOUT });
  await page.waitForSelector('form[action="/login"] input[name="token"]', { timeout: TIMEOUT });
  await page.type('input[name="token"]', token);
  await Promise.all([page.waitForNavigation({ timeout: TIMEOUT }), page.click('button[type="submit"]')]);
  await page.waitForSelector('#main table.jobs, #main h1', { timeout: TIMEOUT });
}

// A PNG screenshot's pixels against the background colour `bg`, counted by drawing it into a 2D
// canvas: how many differ from it (drawn), how many of those are coloured, and the distinct grey
// levels (8-bit luma) of the drawn ones, a level counted only if it holds at least `min` pixels
// (antialiased edges blend into a few sparse levels).
async function pixelStats(page, png, bg, min = 1) {
  return page.evaluate(async (b64, bg, min) => {
    const img = new Image();
    img.src = `data:image/png;base64,${b64}`;
    await img.decode();
    const c = document.createElement('canvas');
    c.width = img.width; c.height = img.height;
    const ctx = c.getContext('2d');
    ctx.drawImage(img, 0, 0);
    const d = ctx.getImageData(0, 0, c.width, c.height).data;
    const count = new Array(256).fill(0);
    let n = 0, coloured = 0;
    for (let i = 0; i < d.length; i += 4) {
      const diff = Math.abs(d[i] - bg[0]) + Math.abs(d[i + 1] - bg[1]) + Math.abs(d[i + 2] - bg[2]);
      if (diff <= 40) continue;
      ++n;
      if (Math.max(d[i], d[i + 1], d[i + 2]) - Math.min(d[i], d[i + 1], d[i + 2]) > 40) ++coloured;
      ++count[Math.round(0.2126 * d[i] + 0.7152 * d[i + 1] + 0.0722 * d[i + 2])];
    }
    return { total: d.length / 4, drawn: n, coloured, pixels: n, levels: count.filter((k) => k >= min).length };
  }, png.toString('base64'), bg, min);
}

// A logged-in page that collects its script errors, once `selector` shows; marked so that a
// reload (which would drop the mark) is seen.
async function openAt(browser, url, token, selector) {
  const page = await browser.newPage();
  page.setDefaultTimeout(TIMEOUT);
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  await login(page, url, token);
  await page.waitForSelector(selector);
  await page.evaluate(() => { window.__gonioSameDocument = true; });
  return { page, errors };
}

async function watch(url, token, job, shots, go) {
  const browser = await launch();
  try {
    const { page, errors } = await openAt(browser, url, token, `.bar[data-job="${job}"]`);
    // The test starts the worker when it reads this line, so the bar is seen moving.
    const before = await page.$eval(`.bar[data-job="${job}"]`, (b) => b.getAttribute('aria-valuenow'));
    console.log(`WATCHING ${before}`);
    const seen = new Set();
    const start = Date.now();
    for (;;) {
      const v = await page.$eval(`.bar[data-job="${job}"]`, (b) => Number(b.getAttribute('aria-valuenow')));
      seen.add(v);
      if (v >= 100) break;
      if (Date.now() - start > TIMEOUT) throw new Error(`bar stuck at ${v}%`);
      await new Promise((r) => setTimeout(r, 200));
    }
    const same = await page.evaluate(() => window.__gonioSameDocument === true);
    if (!same) throw new Error('the page reloaded while the job ran');
    await page.waitForFunction((j) => {
      const row = document.querySelector(`tr[data-job="${j}"] .state`);
      return row && row.textContent === 'SUCCEEDED';
    }, {}, job);
    await page.screenshot({ path: path.join(shots, 'list.png') });
    console.log('FINISHED');
    while (!require('fs').existsSync(go)) {
      if (Date.now() - start > TIMEOUT) throw new Error(`no ${go}`);
      await new Promise((r) => setTimeout(r, 100));
    }

    const clicked = Date.now();
    await page.click(`a[href="#/job/${job}"]`);
    await page.waitForSelector('#lobe');
    await page.waitForFunction(() => window.gonioViewer && window.gonioViewer.ready(), { polling: 50 });
    const readyMs = Date.now() - clicked;
    const timings = await page.evaluate(() => window.gonioViewer.timings ? window.gonioViewer.timings() : {});
    await new Promise((r) => setTimeout(r, 1500));  // a few frames
    await page.waitForFunction(() => document.querySelector('#albedo circle') !== null);
    const canvas = await page.$('#lobe');
    const png = await canvas.screenshot({ path: path.join(shots, 'lobe.png') });
    const pixels = await pixelStats(page, png, [0x10, 0x12, 0x18]);
    // Lit shading: the lobe alone in one plain grey, lit, then flat (the shades a flat lobe shows
    // come from its antialiased rim only).
    const frames = () => page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    await page.evaluate(() => { window.gonioViewer.setGuides(false); window.gonioViewer.setColouring('plain'); });
    await frames();
    const litPng = await canvas.screenshot({ path: path.join(shots, 'lobe-lit.png') });
    await page.evaluate(() => window.gonioViewer.setLit(false));
    await frames();
    const flatPng = await canvas.screenshot({ path: path.join(shots, 'lobe-flat.png') });
    await page.evaluate(() => { window.gonioViewer.setLit(true); window.gonioViewer.setGuides(true); window.gonioViewer.setColouring('value'); });
    await frames();
    const { pixels: litPixels, levels: litLevels } = await pixelStats(page, litPng, [0x10, 0x12, 0x18], 8);
    const { pixels: flatPixels, levels: flatLevels } = await pixelStats(page, flatPng, [0x10, 0x12, 0x18], 8);
    const shading = { lit: { pixels: litPixels, levels: litLevels }, flat: { pixels: flatPixels, levels: flatLevels } };

    // The value under the cursor at the lobe's brightest visible point (its peak may lie near the
    // horizon behind the rest of the lobe, where no pointer reaches it).
    const top = await page.evaluate(() => window.gonioViewer.peak());
    const peak = await page.evaluate(() => window.gonioViewer.visiblePeak());
    if (!peak) throw new Error('no point of the lobe is visible at its own screen position');
    const at = await page.evaluate((p) => window.gonioViewer.screenOf(p.theta, p.phi), peak);
    await page.evaluate(() => { delete document.getElementById('probe').dataset.value; });
    await page.mouse.move(at.x + 1, at.y + 1);
    await page.mouse.move(at.x, at.y, { steps: 3 });
    await page.waitForFunction(() => document.getElementById('probe').dataset.value !== undefined);
    const probe = await page.$eval('#probe', (p) => ({
      text: p.textContent, theta: Number(p.dataset.theta), phi: Number(p.dataset.phi),
      incident_theta: Number(p.dataset.incidentTheta), incident_phi: Number(p.dataset.incidentPhi),
      value: JSON.parse(p.dataset.value) }));
    // Keyboard: the wavelength slider moves from "colour" to the first bin with an arrow key.
    await page.focus('#wavelength');
    await page.keyboard.press('ArrowRight');
    const wl = await page.$eval('#wavelength-value', (o) => o.textContent);
    await page.screenshot({ path: path.join(shots, 'job.png'), fullPage: true });
    await page.$eval('#viewer-section', (e) => e.scrollIntoView());
    const attempts = await page.$eval('#tasks', (t) => t.textContent);
    const viewer = await page.$('#viewer-section');
    await viewer.screenshot({ path: path.join(shots, 'viewer.png') });
    // Narrow: the viewer stacks into one column and still fits.
    await page.setViewport({ width: 420, height: 800 });
    await new Promise((r) => setTimeout(r, 500));
    const narrow = await page.evaluate(() => ({ scroll: document.documentElement.scrollWidth,
                                                 width: window.innerWidth }));
    await page.screenshot({ path: path.join(shots, 'narrow.png') });
    console.log('RESULT ' + JSON.stringify({ seen: [...seen].sort((a, b) => a - b), pixels, top, peak, probe,
                                              wavelength_after_key: wl, narrow, attempts, errors,
                                              ready_ms: readyMs, timings, shading }));
  } finally {
    await browser.close();
  }
}

async function sweep(url, token, id, jobs, shots) {
  const browser = await launch();
  try {
    const bar = `li[data-sweep="${id}"] .bar`;
    const { page, errors } = await openAt(browser, url, token, bar);
    console.log(`WATCHING ${await page.$eval(bar, (b) => b.getAttribute('aria-valuenow'))}`);
    const seen = [];
    const start = Date.now();
    for (;;) {
      const v = await page.$eval(bar, (b) => Number(b.getAttribute('aria-valuenow')));
      if (seen[seen.length - 1] !== v) seen.push(v);
      if (v >= 100) break;
      if (Date.now() - start > TIMEOUT) throw new Error(`sweep bar stuck at ${v}%`);
      await new Promise((r) => setTimeout(r, 200));
    }
    await page.waitForFunction((s) => {
      const st = document.querySelector(`li[data-sweep="${s}"] .state`);
      return st && st.textContent === 'SUCCEEDED';
    }, {}, id);
    const same = await page.evaluate(() => window.__gonioSameDocument === true);
    if (!same) throw new Error('the page reloaded while the sweep ran');
    const line = await page.$eval(`li[data-sweep="${id}"]`, (li) => li.textContent);
    const label = await page.$eval(bar, (b) => b.querySelector('em').textContent);
    const rows = await page.$$eval(`tr[data-job] span[data-sweep="${id}"]`, (s) => s.length);
    await page.screenshot({ path: path.join(shots, 'sweep.png') });
    console.log(`RESULT ${JSON.stringify({ seen, line, label, rows, jobs: Number(jobs), errors })}`);
  } finally {
    await browser.close();
  }
}

async function roles(url, clientToken, adminToken, job, shots) {
  const browser = await launch();
  try {
    const out = {};
    // No token: the login page, and the API says 401 UNAUTHENTICATED.
    {
      const ctx = await browser.createBrowserContext();
      const page = await ctx.newPage();
      page.setDefaultTimeout(TIMEOUT);
      await page.goto(url, { waitUntil: 'load' });
      out.no_token_has_login_form = (await page.$('form[action="/login"] input[name="token"]')) !== null;
      out.no_token_has_jobs = (await page.$('table.jobs')) !== null;
      out.no_token_api = await page.evaluate(async () => {
        const r = await fetch('/api/jobs');
        return { status: r.status, body: await r.json() };
      });
      await page.screenshot({ path: path.join(shots, 'login.png') });
      await ctx.close();
    }
    // Another client: the job is not in its list, its page is the refusal (issue 27: a client
    // sees its own jobs only), there is no button, and the API refuses the cancel even with the
    // session's CSRF token.
    {
      const ctx = await browser.createBrowserContext();
      const page = await ctx.newPage();
      page.setDefaultTimeout(TIMEOUT);
      await login(page, url, clientToken);
      out.client_lists_job = (await page.$(`tr[data-job="${job}"]`)) !== null;
      await page.goto(`${url}#/job/${job}`, { waitUntil: 'load' });
      await page.waitForSelector('#main p.error');
      out.client_job_page = await page.$eval('#main p.error', (p) => p.textContent);
      out.client_cancel_disabled = await page.$eval('#cancel', (b) => b.disabled).catch(() => true);
      out.client_api_cancel = await page.evaluate(async (j) => {
        const me = await (await fetch('/api/whoami')).json();
        const r = await fetch(`/api/jobs/${j}/cancel`,
                              { method: 'POST', headers: { 'X-Gonio-Csrf': me.csrf } });
        return { status: r.status, body: await r.json() };
      }, job);
      await ctx.close();
    }
    // An admin: clicking the button cancels; retry queues it again.
    {
      const ctx = await browser.createBrowserContext();
      const page = await ctx.newPage();
      page.setDefaultTimeout(TIMEOUT);
      await login(page, url, adminToken);
      await page.goto(`${url}#/job/${job}`, { waitUntil: 'load' });
      await page.waitForSelector('#job-state');
      out.state_after_client = await page.$eval('#job-state', (s) => s.textContent);
      // The page redraws its buttons on every refresh: find and click in one step.
      const clickWhenEnabled = (sel) => page.waitForFunction((s) => {
        const b = document.querySelector(s);
        if (!b || b.disabled) return false;
        b.click();
        return true;
      }, {}, sel);
      await clickWhenEnabled('#cancel');
      await page.waitForFunction(() => document.getElementById('job-state').textContent === 'CANCELLED');
      out.state_after_admin = 'CANCELLED';
      await clickWhenEnabled('#retry');
      await page.waitForFunction(() => ['QUEUED', 'RUNNING'].includes(document.getElementById('job-state').textContent));
      out.state_after_retry = await page.$eval('#job-state', (s) => s.textContent);
      await ctx.close();
    }
    console.log('RESULT ' + JSON.stringify(out));
  } finally {
    await browser.close();
  }
}

(async () => {
  const [mode, ...args] = process.argv.slice(2);
  if (mode === 'watch') await watch(...args);
  else if (mode === 'roles') await roles(...args);
  else if (mode === 'sweep') await sweep(...args);
  else throw new Error(`unknown mode ${mode}`);
})().catch((e) => { console.error(e && e.stack ? e.stack : String(e)); process.exit(1); });
