// The BRDF viewer of a finished job (issue 15): a three.js lobe (radius = BRDF value, colour = its
// sRGB colour as the server computes it), an incident-direction slider, a wavelength slider (or
// "colour"), a polar slice in the plane of incidence, the albedo spectrum with error bars, and the
// value under the cursor, which is BrdfService.Evaluate's -- what `gonio eval` prints.
'use strict';

window.GonioViewer = (() => {
  const N_THETA = 30, N_PHI = 72;
  let state = null;

  const deg = Math.PI / 180;
  const dir = (t, p) => new THREE.Vector3(Math.sin(t * deg) * Math.cos(p * deg),
                                          Math.sin(t * deg) * Math.sin(p * deg), Math.cos(t * deg));
  const fmt = (v) => (Math.abs(v) >= 1000 || (Math.abs(v) < 0.001 && v !== 0) ? v.toExponential(3) : v.toPrecision(4));

  async function post(path, body) {
    const r = await fetch(path, { method: 'POST', credentials: 'same-origin', body: JSON.stringify(body),
                                  headers: { 'Content-Type': 'application/json',
                                             'X-Gonio-Csrf': window.gonioCsrf || '' } });
    const j = await r.json();
    if (!r.ok) throw new Error(`${j.code}: ${j.message}`);
    return j;
  }
  async function get(path) {
    const r = await fetch(path, { credentials: 'same-origin' });
    const j = await r.json();
    if (!r.ok) throw new Error(`${j.code}: ${j.message}`);
    return j;
  }

  function el(tag, attrs = {}, ...kids) {
    const e = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
    for (const c of kids) e.append(c instanceof Node ? c : document.createTextNode(String(c)));
    return e;
  }

  function mount(box, jobId, toast) {
    unmount();
    const incSlider = el('input', { type: 'range', id: 'incident', min: 0, max: 0, step: 1, value: 0,
                                    'aria-describedby': 'incident-value' });
    const incOut = el('output', { id: 'incident-value', for: 'incident' });
    const wlSlider = el('input', { type: 'range', id: 'wavelength', min: 0, max: 0, step: 1, value: 0,
                                   'aria-describedby': 'wavelength-value' });
    const wlOut = el('output', { id: 'wavelength-value', for: 'wavelength' });
    const side = el('select', { id: 'side' }, el('option', { value: 'reflect' }, 'reflection (BRDF)'),
                    el('option', { value: 'transmit' }, 'transmission (BTDF)'));
    const canvas = el('canvas', { id: 'lobe', tabindex: 0, role: 'img',
                                  'aria-label': '3D BRDF lobe; drag or use arrow keys to turn it' });
    const polar = el('canvas', { id: 'polar', width: 480, height: 300, role: 'img',
                                 'aria-label': 'polar slice of the BRDF in the plane of incidence' });
    const albedo = el('svg', { id: 'albedo', viewBox: '0 0 480 260', role: 'img',
                               'aria-label': 'albedo spectrum with error bars' });
    const probeT = el('input', { type: 'number', id: 'probe-theta', min: 0, max: 180, step: 0.5, value: 30, size: 6 });
    const probeP = el('input', { type: 'number', id: 'probe-phi', min: -360, max: 360, step: 1, value: 180, size: 6 });
    const probeBtn = el('button', { id: 'probe-go', type: 'button' }, 'Show value');
    const probe = el('output', { id: 'probe', 'aria-live': 'polite' }, 'Point at the lobe, or enter a direction.');
    box.replaceChildren(
      el('h2', {}, 'BRDF viewer'),
      el('div', { class: 'viewer' },
         el('div', {}, canvas,
            el('div', { class: 'controls' },
               el('label', { for: 'incident' }, 'Incident'), incSlider, incOut,
               el('label', { for: 'wavelength' }, 'Wavelength'), wlSlider, wlOut,
               el('label', { for: 'side' }, 'Side'), side, el('span'),
               el('label', { for: 'probe-theta' }, 'Outgoing θ, φ'),
               el('span', {}, probeT, ' ', probeP, ' ', probeBtn), el('span'))),
         el('div', {}, el('h3', {}, 'Value under the cursor'), probe,
            el('h3', {}, 'Polar slice (plane of incidence)'), polar,
            el('h3', {}, 'Albedo'), albedo)));
    box.querySelector('#albedo').outerHTML = '<svg id="albedo" viewBox="0 0 480 260" role="img" aria-label="albedo spectrum with error bars"></svg>';

    const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    renderer.setClearColor(0x101218);
    const scene = new THREE.Scene();
    const camera = new THREE.PerspectiveCamera(40, 4 / 3, 0.01, 100);
    camera.up.set(0, 0, 1);
    camera.position.set(2.2, -2.6, 1.9);
    const controls = new THREE.OrbitControls(camera, canvas);
    controls.target.set(0, 0, 0.3);
    controls.enableKeys = true;
    controls.keys = { LEFT: 37, UP: 38, RIGHT: 39, BOTTOM: 40 };
    controls.update();
    // The surface, its normal and the incident direction for reference.
    const disk = new THREE.Mesh(new THREE.CircleGeometry(1.05, 64),
                                new THREE.MeshBasicMaterial({ color: 0x3a3f4b, side: THREE.DoubleSide, transparent: true, opacity: 0.5 }));
    scene.add(disk);
    scene.add(new THREE.PolarGridHelper(1.05, 12, 4, 64, 0x666c7a, 0x4a4f5b).rotateX(Math.PI / 2));
    const incLine = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(0, 0, 0), 1.3, 0xffd24a, 0.08, 0.05);
    scene.add(incLine);
    let lobe = null;

    state = { renderer, controls, jobId, stop: false, grid: null, describe: null, max: 1, lobe: null, camera };

    function resize() {
      const w = canvas.clientWidth || 640, h = canvas.clientHeight || 480;
      renderer.setSize(w, h, false);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
    }
    const loop = () => {
      if (state === null || state.stop) return;
      resize();
      controls.update();
      renderer.render(scene, camera);
      requestAnimationFrame(loop);
    };

    function bin() { return Number(wlSlider.value) - 1; }  // -1: colour (mean over bins)
    function radiusOf(values) {
      const b = bin();
      if (b >= 0) return values[b];
      return values.reduce((a, v) => a + v, 0) / values.length;
    }

    function buildLobe() {
      const g = state.grid;
      if (lobe) { scene.remove(lobe); lobe.geometry.dispose(); }
      const nt = g.theta_deg.length, np = g.phi_deg.length;
      const r = g.value.map(radiusOf);
      const max = Math.max(1e-30, ...r);
      state.max = max;
      const pos = [], col = [], idx = [];
      const sign = side.value === 'reflect' ? 1 : -1;
      // Vertex 0: the pole (theta 0 or 180), the mean of the first ring.
      let pole = 0, pr = 0, pg = 0, pb = 0;
      for (let j = 0; j < np; ++j) { pole += r[j]; pr += g.rgb[j][0]; pg += g.rgb[j][1]; pb += g.rgb[j][2]; }
      pos.push(0, 0, sign * pole / np / max); col.push(pr / np, pg / np, pb / np);
      for (let i = 0; i < nt; ++i) {
        for (let j = 0; j < np; ++j) {
          const k = i * np + j;
          const v = dir(g.theta_deg[i], g.phi_deg[j]).multiplyScalar(r[k] / max);
          pos.push(v.x, v.y, v.z);
          col.push(...g.rgb[k]);
        }
      }
      const at = (i, j) => 1 + i * np + (j % np);
      for (let j = 0; j < np; ++j) idx.push(0, at(0, j), at(0, j + 1));
      for (let i = 0; i + 1 < nt; ++i) {
        for (let j = 0; j < np; ++j) {
          idx.push(at(i, j), at(i + 1, j), at(i + 1, j + 1), at(i, j), at(i + 1, j + 1), at(i, j + 1));
        }
      }
      const geo = new THREE.BufferGeometry();
      geo.setAttribute('position', new THREE.Float32BufferAttribute(pos, 3));
      geo.setAttribute('color', new THREE.Float32BufferAttribute(col, 3));
      geo.setIndex(idx);
      lobe = new THREE.Mesh(geo, new THREE.MeshBasicMaterial({ vertexColors: THREE.VertexColors, side: THREE.DoubleSide }));
      state.lobe = lobe;
      scene.add(lobe);
      drawPolar();
    }

    function drawPolar() {
      const g = state.grid, ctx = polar.getContext('2d');
      const W = polar.width, H = polar.height, cx = W / 2, cy = H - 24, R = Math.min(W / 2 - 20, H - 40);
      ctx.clearRect(0, 0, W, H);
      ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, W, H);
      ctx.strokeStyle = '#ccc'; ctx.fillStyle = '#555'; ctx.font = '12px sans-serif';
      for (const f of [0.25, 0.5, 0.75, 1]) { ctx.beginPath(); ctx.arc(cx, cy, R * f, Math.PI, 2 * Math.PI); ctx.stroke(); }
      for (let a = 0; a <= 180; a += 30) {
        ctx.beginPath(); ctx.moveTo(cx, cy); ctx.lineTo(cx + R * Math.cos(a * deg), cy - R * Math.sin(a * deg)); ctx.stroke();
      }
      const inc = state.describe.incident[Number(incSlider.value)];
      const phiNear = (target) => {
        let best = 0, bd = 1e9;
        g.phi_deg.forEach((p, j) => { const d = Math.abs(((p - target) % 360 + 540) % 360 - 180); if (d < bd) { bd = d; best = j; } });
        return best;
      };
      const jf = phiNear(inc.phi_deg + 180), jb = phiNear(inc.phi_deg);
      const nt = g.theta_deg.length, np = g.phi_deg.length;
      const pts = [];
      for (let i = nt - 1; i >= 0; --i) pts.push([-(side.value === 'reflect' ? g.theta_deg[i] : 180 - g.theta_deg[i]), radiusOf(g.value[i * np + jb])]);
      for (let i = 0; i < nt; ++i) pts.push([(side.value === 'reflect' ? g.theta_deg[i] : 180 - g.theta_deg[i]), radiusOf(g.value[i * np + jf])]);
      ctx.strokeStyle = '#2456c9'; ctx.lineWidth = 2; ctx.beginPath();
      pts.forEach(([t, v], k) => {
        const a = (90 - t) * deg, rr = R * v / state.max;
        const x = cx + rr * Math.cos(a), y = cy - rr * Math.sin(a);
        k ? ctx.lineTo(x, y) : ctx.moveTo(x, y);
      });
      ctx.stroke();
      ctx.fillStyle = '#333';
      ctx.fillText(`max ${fmt(state.max)} 1/sr; left: φ ${inc.phi_deg}°, right: φ ${inc.phi_deg + 180}°`, 8, 16);
      ctx.fillText('θ 90°', 4, cy + 16); ctx.fillText('0°', cx - 6, cy + 16); ctx.fillText('90°', W - 30, cy + 16);
    }

    async function drawAlbedo() {
      const inc = state.describe.incident[Number(incSlider.value)];
      const svg = document.getElementById('albedo');
      let a;
      try { a = await get(`/api/jobs/${jobId}/albedo?theta=${inc.theta_deg}&phi=${inc.phi_deg}`); } catch (e) { toast(e.message); return; }
      const W = 480, H = 260, L = 44, B = 30, T = 14, Rr = 10;
      const wl = a.wavelength_nm, lo = wl[0] - 10, hi = wl[wl.length - 1] + 10;
      const ymax = Math.max(0.05, ...a.reflectance.map((v, i) => v + 2 * a.reflectance_stddev[i]),
                            ...a.transmittance.map((v, i) => v + 2 * a.transmittance_stddev[i])) * 1.05;
      const X = (w) => L + (W - L - Rr) * (w - lo) / (hi - lo), Y = (v) => H - B - (H - B - T) * v / ymax;
      let s = `<rect x="0" y="0" width="${W}" height="${H}" fill="#fff"/>`;
      s += `<line x1="${L}" y1="${H - B}" x2="${W - Rr}" y2="${H - B}" stroke="#888"/><line x1="${L}" y1="${T}" x2="${L}" y2="${H - B}" stroke="#888"/>`;
      for (let k = 0; k <= 4; ++k) { const v = ymax * k / 4; s += `<text x="${L - 4}" y="${Y(v) + 4}" font-size="11" text-anchor="end">${v.toFixed(2)}</text>`; }
      for (let w = 400; w <= 750; w += 50) { s += `<text x="${X(w)}" y="${H - B + 14}" font-size="11" text-anchor="middle">${w}</text>`; }
      s += `<text x="${W / 2}" y="${H - 3}" font-size="11" text-anchor="middle">wavelength, nm</text>`;
      const series = (vals, sd, colour, name) => {
        let p = '';
        vals.forEach((v, i) => {
          p += `${i ? 'L' : 'M'}${X(wl[i]).toFixed(1)},${Y(v).toFixed(1)}`;
          s += `<line x1="${X(wl[i])}" x2="${X(wl[i])}" y1="${Y(v - 2 * sd[i])}" y2="${Y(v + 2 * sd[i])}" stroke="${colour}"/>`;
          s += `<circle cx="${X(wl[i])}" cy="${Y(v)}" r="2.5" fill="${colour}"><title>${name} ${wl[i]} nm: ${fmt(v)} ± ${fmt(2 * sd[i])}</title></circle>`;
        });
        s += `<path d="${p}" fill="none" stroke="${colour}" stroke-width="1.5"/>`;
      };
      series(a.reflectance, a.reflectance_stddev, '#2456c9', 'reflectance');
      if (a.transmittance.some((v) => v > 0)) series(a.transmittance, a.transmittance_stddev, '#c96a24', 'transmittance');
      s += `<text x="${L + 8}" y="${T + 10}" font-size="12" fill="#2456c9">reflectance</text>`;
      if (a.transmittance.some((v) => v > 0)) s += `<text x="${L + 90}" y="${T + 10}" font-size="12" fill="#c96a24">transmittance</text>`;
      s += `<text x="${W - Rr}" y="${T + 10}" font-size="11" text-anchor="end">error bars ±2σ; θi ${inc.theta_deg}°</text>`;
      svg.innerHTML = s;
    }

    async function loadGrid() {
      const inc = state.describe.incident[Number(incSlider.value)];
      incOut.textContent = `θ ${inc.theta_deg}°, φ ${inc.phi_deg}°`;
      incLine.setDirection(dir(inc.theta_deg, inc.phi_deg));
      state.ready = false;
      try {
        state.grid = await get(`/api/jobs/${jobId}/grid?theta_i=${inc.theta_deg}&phi_i=${inc.phi_deg}` +
                               `&n_theta=${N_THETA}&n_phi=${N_PHI}&side=${side.value}`);
      } catch (e) { toast(e.message); return; }
      buildLobe();
      drawAlbedo();
      state.ready = true;
    }

    let probeSeq = 0;
    async function showValue(theta, phi) {
      const inc = state.describe.incident[Number(incSlider.value)];
      const seq = ++probeSeq;
      let r;
      try {
        r = await post(`/api/jobs/${jobId}/evaluate`, { incoming: [inc], outgoing: [{ theta_deg: theta, phi_deg: phi }] });
      } catch (e) { probe.textContent = e.message; return; }
      if (seq !== probeSeq) return;
      const v = r.value[0].value;
      const b = bin();
      const shown = b >= 0 ? `${fmt(v[b])} 1/sr at ${r.wavelength_nm[b]} nm` : `${fmt(v.reduce((a, x) => a + x, 0) / v.length)} 1/sr (mean over bins)`;
      probe.dataset.theta = theta; probe.dataset.phi = phi;
      probe.dataset.incidentTheta = inc.theta_deg; probe.dataset.incidentPhi = inc.phi_deg;
      probe.dataset.value = JSON.stringify(v);
      probe.textContent = `θo ${theta.toFixed(2)}°, φo ${phi.toFixed(2)}°: f = ${shown}`;
    }

    // The direction of the lobe's surface under a page point (the nearest surface the view ray
    // meets), or null where the ray misses the lobe.
    const ray = new THREE.Raycaster();
    state.directionAt = (clientX, clientY) => {
      if (!lobe) return null;
      const rect = canvas.getBoundingClientRect();
      const m = new THREE.Vector2(((clientX - rect.left) / rect.width) * 2 - 1, -((clientY - rect.top) / rect.height) * 2 + 1);
      ray.setFromCamera(m, camera);
      const hit = ray.intersectObject(lobe)[0];
      if (!hit) return null;
      const p = hit.point.clone().normalize();
      const theta = Math.acos(Math.max(-1, Math.min(1, p.z))) / deg;
      let phi = Math.atan2(p.y, p.x) / deg;
      if (phi < 0) phi += 360;
      return { theta, phi };
    };
    let hoverPending = null;
    canvas.addEventListener('mousemove', (ev) => {
      const d = state.directionAt(ev.clientX, ev.clientY);
      if (!d) return;
      clearTimeout(hoverPending);
      hoverPending = setTimeout(() => showValue(d.theta, d.phi), 60);
    });
    probeBtn.addEventListener('click', () => showValue(Number(probeT.value), Number(probeP.value)));
    for (const i of [probeT, probeP]) i.addEventListener('keydown', (e) => { if (e.key === 'Enter') probeBtn.click(); });
    incSlider.addEventListener('change', loadGrid);
    incSlider.addEventListener('input', () => {
      const inc = state.describe.incident[Number(incSlider.value)];
      incOut.textContent = `θ ${inc.theta_deg}°, φ ${inc.phi_deg}°`;
    });
    wlSlider.addEventListener('input', () => {
      const b = bin();
      wlOut.textContent = b < 0 ? 'colour' : `${state.describe.wavelength_nm[b]} nm`;
      wlSlider.setAttribute('aria-valuetext', wlOut.textContent);
      if (state.grid) buildLobe();
    });
    side.addEventListener('change', loadGrid);

    (async () => {
      try { state.describe = await get(`/api/jobs/${jobId}/describe`); } catch (e) { toast(e.message); return; }
      const d = state.describe;
      incSlider.max = d.incident.length - 1;
      // Start at the incident direction nearest 30 degrees: a lobe off the pole reads best.
      let best = 0;
      d.incident.forEach((x, i) => { if (Math.abs(x.theta_deg - 30) < Math.abs(d.incident[best].theta_deg - 30)) best = i; });
      incSlider.value = best;
      wlSlider.max = d.wavelength_nm.length;
      wlOut.textContent = 'colour';
      wlSlider.setAttribute('aria-valuetext', 'colour');
      await loadGrid();
      requestAnimationFrame(loop);
    })();
  }

  function unmount() {
    if (state) {
      state.stop = true;
      state.controls.dispose();
      state.renderer.dispose();
      state = null;
    }
  }

  // The grid's points by decreasing value (at the chosen wavelength, or the mean over bins).
  function byValue() {
    const g = state.grid, np = g.phi_deg.length;
    const bin = Number(document.getElementById('wavelength').value) - 1;
    return g.value.map((v, k) => ({ theta: g.theta_deg[Math.floor(k / np)], phi: g.phi_deg[k % np],
                                    value: bin >= 0 ? v[bin] : v.reduce((a, y) => a + y, 0) / v.length }))
      .sort((a, b) => b.value - a.value);
  }
  // Angle between two directions given in degrees.
  function degreesApart(a, b) {
    const u = dir(a.theta, a.phi), v = dir(b.theta, b.phi);
    return Math.acos(Math.max(-1, Math.min(1, u.dot(v)))) / deg;
  }

  // For tests and scripting: where on the page a direction's lobe point is, what lies under a
  // page point, and the lobe's peak.
  window.gonioViewer = {
    ready: () => !!(state && state.ready && state.lobe),
    peak: () => byValue()[0],
    // The brightest point that is not hidden from the camera behind another part of the lobe
    // (a peak near the horizon often is): the one a pointer can reach.
    // The brightest grid point that a pointer reaches: the lobe's surface there is hit at its own
    // screen position and a pixel either side (a point on a rim seen edge-on, like a lobe's
    // grazing edge, is hit at one exact position only).
    visiblePeak: () => {
      for (const p of byValue()) {
        const at = window.gonioViewer.screenOf(p.theta, p.phi);
        const near = [[0, 0], [1, 0], [-1, 0], [0, 1], [0, -1], [1, 1]].every(([dx, dy]) => {
          const d = state.directionAt(at.x + dx, at.y + dy);
          return d && degreesApart(d, p) < 2;
        });
        if (near) return p;
      }
      return null;
    },
    directionAt: (x, y) => state.directionAt(x, y),
    screenOf: (theta, phi) => {
      const g = state.grid, np = g.phi_deg.length;
      const i = g.theta_deg.reduce((b, t, k) => (Math.abs(t - theta) < Math.abs(g.theta_deg[b] - theta) ? k : b), 0);
      const j = g.phi_deg.reduce((b, p, k) => (Math.abs(p - phi) < Math.abs(g.phi_deg[b] - phi) ? k : b), 0);
      const pos = state.lobe.geometry.attributes.position;
      const v = new THREE.Vector3().fromBufferAttribute(pos, 1 + i * np + j).project(state.camera);
      const rect = state.renderer.domElement.getBoundingClientRect();
      return { x: rect.left + (v.x + 1) / 2 * rect.width, y: rect.top + (1 - v.y) / 2 * rect.height };
    },
  };

  return { mount, unmount };
})();
