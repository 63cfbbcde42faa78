// The BRDF viewer of a finished job (issue 15): a three.js lobe (radius = BRDF value; colour = the
// value on a colour scale, or the spectrum's sRGB colour as the server computes it, or plain grey
// to read the shape), lit by a key and a fill light that follow the camera (issue 30: a flat-shaded
// lobe's 3D shape was hard to read), with theta/phi marks, a value scale on the ground rings and a
// colour bar; an incident-direction slider, a wavelength slider (or "mean over bins"), a polar slice
// in the plane of incidence with a radial value scale, the albedo spectrum with error bars, and the
// value under the cursor, which is BrdfService.Evaluate's -- what `gonio eval` prints.
'use strict';

window.GonioViewer = (() => {
  const N_THETA = 30, N_PHI = 72;
  let state = null;

  const deg = Math.PI / 180;
  const dir = (t, p) => new THREE.Vector3(Math.sin(t * deg) * Math.cos(p * deg),
                                          Math.sin(t * deg) * Math.sin(p * deg), Math.cos(t * deg));
  const fmt = (v) => (Math.abs(v) >= 1000 || (Math.abs(v) < 0.001 && v !== 0) ? v.toExponential(3) : v.toPrecision(4));

  // Viridis (matplotlib's, at nine stops): perceptually even, readable in grey and by most colour-
  // blind readers. Written out here because three.js ships no colour maps.
  const VIRIDIS = [[68, 1, 84], [71, 45, 123], [59, 82, 139], [44, 114, 142], [33, 145, 140],
                   [40, 174, 128], [94, 201, 98], [173, 220, 48], [253, 231, 37]];
  function viridis(t) {
    const x = Math.max(0, Math.min(1, t)) * (VIRIDIS.length - 1), i = Math.min(VIRIDIS.length - 2, Math.floor(x)), f = x - i;
    return VIRIDIS[i].map((c, k) => (c + f * (VIRIDIS[i + 1][k] - c)) / 255);
  }
  const css = (c) => `rgb(${c.map((v) => Math.round(255 * v)).join(',')})`;

  // A text label that always faces the camera and is drawn over the lobe.
  function label(text, size = 0.07, colour = '#d8dbe3') {
    const c = document.createElement('canvas');
    const ctx = c.getContext('2d');
    ctx.font = '28px sans-serif';
    c.width = Math.ceil(ctx.measureText(text).width) + 8; c.height = 36;
    ctx.font = '28px sans-serif'; ctx.fillStyle = colour; ctx.textBaseline = 'middle';
    ctx.fillText(text, 4, 18);
    const tex = new THREE.CanvasTexture(c);
    tex.minFilter = THREE.LinearFilter;
    const sp = new THREE.Sprite(new THREE.SpriteMaterial({ map: tex, depthTest: false, transparent: true }));
    sp.scale.set(size * c.width / c.height, size, 1);
    sp.renderOrder = 2;
    return sp;
  }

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
    const colouring = el('select', { id: 'colouring' },
                         el('option', { value: 'value' }, 'value (colour bar)'),
                         el('option', { value: 'srgb' }, 'spectrum (sRGB)'),
                         el('option', { value: 'plain' }, 'plain grey'));
    const canvas = el('canvas', { id: 'lobe', tabindex: 0, role: 'img',
                                  'aria-label': '3D BRDF lobe; drag or use arrow keys to turn it' });
    const scaleBar = el('canvas', { id: 'lobe-scale', width: 120, height: 210, 'aria-hidden': 'true' });
    const tip = el('div', { id: 'lobe-tip', role: 'tooltip', hidden: '' });
    const lobeBox = el('div', { class: 'lobe-wrap' }, canvas, scaleBar, tip);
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
         el('div', {}, lobeBox,
            el('div', { class: 'controls' },
               el('label', { for: 'incident' }, 'Incident'), incSlider, incOut,
               el('label', { for: 'wavelength' }, 'Wavelength'), wlSlider, wlOut,
               el('label', { for: 'side' }, 'Side'), side, el('span'),
               el('label', { for: 'colouring' }, 'Colour'), colouring, el('span'),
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
    // Lights that turn with the camera: a key light above and to the right of the eye, a weaker
    // fill from the left, and an ambient term so no side of the lobe is black.
    scene.add(camera);
    scene.add(new THREE.AmbientLight(0xffffff, 0.32));
    const key = new THREE.DirectionalLight(0xffffff, 0.78);
    key.position.set(1.2, 1.6, 0.4);
    camera.add(key);
    const fill = new THREE.DirectionalLight(0xffffff, 0.22);
    fill.position.set(-1.5, -0.3, 0.6);
    camera.add(fill);
    // The surface, its normal and the incident direction for reference. The ground rings are the
    // value scale (radius 1 is the largest value shown), the dome's circles the theta marks.
    const guides = new THREE.Group();
    guides.add(new THREE.Mesh(new THREE.CircleGeometry(1.0, 64),
                              new THREE.MeshBasicMaterial({ color: 0x3a3f4b, side: THREE.DoubleSide, transparent: true, opacity: 0.5 })));
    guides.add(new THREE.PolarGridHelper(1.0, 12, 4, 64, 0x666c7a, 0x4a4f5b).rotateX(Math.PI / 2));
    const lineMat = new THREE.LineBasicMaterial({ color: 0x8a90a0, transparent: true, opacity: 0.55 });
    const circle = (r, z) => {
      const pts = [];
      for (let k = 0; k <= 96; ++k) pts.push(new THREE.Vector3(r * Math.cos(2 * Math.PI * k / 96), r * Math.sin(2 * Math.PI * k / 96), z));
      return new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts), lineMat);
    };
    const dome = new THREE.Group();
    for (const t of [30, 60]) {
      dome.add(circle(Math.sin(t * deg), Math.cos(t * deg)));
      const l = label(`θ ${t}°`, 0.065);
      l.position.copy(dir(t, 225).multiplyScalar(1.04));
      dome.add(l);
    }
    // The normal (theta 0).
    dome.add(new THREE.Line(new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(0, 0, 0), new THREE.Vector3(0, 0, 1.1)]), lineMat));
    const n0 = label('θ 0° (normal)', 0.065);
    n0.position.set(0.02, 0, 1.16);
    dome.add(n0);
    for (const p of [0, 90, 180, 270]) {
      const l = label(`φ ${p}°`, 0.075);
      l.position.copy(dir(90, p).multiplyScalar(1.17));
      guides.add(l);
    }
    // Ring labels: the value of f at each ring's radius, set when a lobe is built.
    const ringLabels = new THREE.Group();
    guides.add(ringLabels);
    scene.add(guides);
    scene.add(dome);
    const incLine = new THREE.ArrowHelper(new THREE.Vector3(0, 0, 1), new THREE.Vector3(0, 0, 0), 1.3, 0xffd24a, 0.08, 0.05);
    scene.add(incLine);
    // The hovered point.
    const marker = new THREE.Mesh(new THREE.SphereGeometry(0.022, 12, 8), new THREE.MeshBasicMaterial({ color: 0xff4d6d, depthTest: false }));
    marker.renderOrder = 3;
    marker.visible = false;
    scene.add(marker);
    let lobe = null;
    let lit = true;

    const t0 = performance.now();
    const timings = {};
    state = { renderer, controls, jobId, stop: false, grid: null, describe: null, max: 1, lobe: null, camera,
              timings, frames: 0 };

    function resize() {
      const w = canvas.clientWidth || 640, h = canvas.clientHeight || 480;
      renderer.setSize(w, h, false);
      camera.aspect = w / h;
      camera.updateProjectionMatrix();
    }
    // Frames on demand: a turn of the view, a new lobe, the hover marker or a resize asks for one.
    // (A frame every vsync kept software GL busy on both cores of a small machine, and the page
    // took 30 s to get its grid.)
    let framePending = false;
    const frame = () => {
      framePending = false;
      if (state === null || state.stop) return;
      resize();
      const r0 = performance.now();
      renderer.render(scene, camera);
      timings.frames = (timings.frames || 0) + 1;
      timings.render_ms = (timings.render_ms || 0) + (performance.now() - r0);
      if (state.lobe && !state.ready && state.gridLoaded) {
        state.ready = true;
        timings.ready_ms = performance.now() - t0;
      }
    };
    const invalidate = () => {
      if (framePending) return;
      framePending = true;
      requestAnimationFrame(frame);
    };
    controls.addEventListener('change', invalidate);
    window.addEventListener('resize', invalidate);
    state.onResize = invalidate;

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
      const mode = colouring.value;
      const colourOf = (k, value) => (mode === 'srgb' ? g.rgb[k] : mode === 'plain' ? [0.78, 0.8, 0.84] : viridis(value / max));
      let pole = 0, pr = 0, pg = 0, pb = 0;
      for (let j = 0; j < np; ++j) {
        pole += r[j];
        const c = colourOf(j, r[j]);
        pr += c[0]; pg += c[1]; pb += c[2];
      }
      pos.push(0, 0, sign * pole / np / max);
      col.push(...(mode === 'value' ? viridis(pole / np / max) : [pr / np, pg / np, pb / np]));
      for (let i = 0; i < nt; ++i) {
        for (let j = 0; j < np; ++j) {
          const k = i * np + j;
          const v = dir(g.theta_deg[i], g.phi_deg[j]).multiplyScalar(r[k] / max);
          pos.push(v.x, v.y, v.z);
          col.push(...colourOf(k, r[k]));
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
      geo.computeVertexNormals();
      lobe = new THREE.Mesh(geo, lit
        ? new THREE.MeshPhongMaterial({ vertexColors: THREE.VertexColors, side: THREE.DoubleSide, shininess: 18, specular: 0x1c1c1c })
        : new THREE.MeshBasicMaterial({ vertexColors: THREE.VertexColors, side: THREE.DoubleSide }));
      state.lobe = lobe;
      scene.add(lobe);
      invalidate();
      // Ring labels along phi 300 (away from the usual forward lobe at phi 180).
      ringLabels.children.slice().forEach((c) => { ringLabels.remove(c); c.material.map.dispose(); c.material.dispose(); });
      for (const f of [0.25, 0.5, 0.75, 1]) {
        const l = label(fmt(f * max), 0.055, '#aeb4c2');
        l.position.copy(dir(90, 300).multiplyScalar(f)).add(new THREE.Vector3(0, 0, 0.03));
        ringLabels.add(l);
      }
      drawScale();
    }

    // The colour bar (value mode) or what colour and radius mean (other modes), over the canvas.
    function drawScale() {
      const ctx = scaleBar.getContext('2d'), W = scaleBar.width, H = scaleBar.height;
      ctx.clearRect(0, 0, W, H);
      ctx.fillStyle = 'rgba(16,18,24,0.72)'; ctx.fillRect(0, 0, W, H);
      ctx.font = '12px sans-serif'; ctx.fillStyle = '#e6e8ee'; ctx.textBaseline = 'middle';
      const b = bin();
      const what = b >= 0 ? `f at ${state.describe.wavelength_nm[b]} nm` : 'f, mean over bins';
      ctx.fillText(what, 8, 12);
      ctx.fillText('1/sr; radius ∝ f', 8, 28);
      if (colouring.value !== 'value') {
        ctx.fillText(colouring.value === 'srgb' ? 'colour: sRGB hue' : 'grey: shape only', 8, 48);
        ctx.fillText(`ring 1 = ${fmt(state.max)}`, 8, 66);
        return;
      }
      const top = 44, bottom = H - 12, x = 10, w = 16;
      for (let y = top; y <= bottom; ++y) {
        ctx.fillStyle = css(viridis((bottom - y) / (bottom - top)));
        ctx.fillRect(x, y, w, 1);
      }
      ctx.strokeStyle = '#e6e8ee'; ctx.fillStyle = '#e6e8ee';
      for (const f of [0, 0.25, 0.5, 0.75, 1]) {
        const y = bottom - f * (bottom - top);
        ctx.beginPath(); ctx.moveTo(x + w, y); ctx.lineTo(x + w + 5, y); ctx.stroke();
        ctx.fillText(fmt(f * state.max), x + w + 8, y);
      }
    }

    // The slice in the plane of incidence, from Evaluate at 0.75 degree steps (the 3D grid's 3
    // degree steps made it jagged), each side scaled to the slice's own largest value.
    const SLICE_STEPS = 120;
    async function loadSlice() {
      const inc = state.describe.incident[Number(incSlider.value)];
      const reflect = side.value === 'reflect';
      const outgoing = [], theta = [];
      for (const [phi, s] of [[inc.phi_deg, -1], [inc.phi_deg + 180, 1]]) {
        for (let i = 0; i < SLICE_STEPS; ++i) {
          const t = (i + 0.5) * 90 / SLICE_STEPS;
          outgoing.push({ theta_deg: reflect ? t : 180 - t, phi_deg: phi });
          theta.push(s * t);
        }
      }
      let r;
      try {
        r = await post(`/api/jobs/${jobId}/evaluate`, { incoming: outgoing.map(() => inc), outgoing });
      } catch (e) { toast(e.message); return; }
      state.slice = { theta, value: r.value.map((v) => v.value), inc };
      timings.slice_ms = performance.now() - t0;
      drawPolar();
    }

    function drawPolar() {
      if (!state.slice) return;
      const ctx = polar.getContext('2d');
      const W = polar.width, H = polar.height, cx = W / 2, cy = H - 24, R = Math.min(W / 2 - 30, H - 44);
      const pts = state.slice.theta.map((t, k) => [t, radiusOf(state.slice.value[k])]);
      // Left (back, phi_i) to right (forward, phi_i + 180).
      pts.sort((a, b) => a[0] - b[0]);
      const max = Math.max(1e-30, ...pts.map((p) => p[1]));
      ctx.clearRect(0, 0, W, H);
      ctx.fillStyle = '#fff'; ctx.fillRect(0, 0, W, H);
      ctx.strokeStyle = '#ccc'; ctx.font = '12px sans-serif';
      for (const f of [0.25, 0.5, 0.75, 1]) { ctx.beginPath(); ctx.arc(cx, cy, R * f, Math.PI, 2 * Math.PI); ctx.stroke(); }
      for (let a = 0; a <= 180; a += 30) {
        ctx.beginPath(); ctx.moveTo(cx, cy); ctx.lineTo(cx + R * Math.cos(a * deg), cy - R * Math.sin(a * deg)); ctx.stroke();
      }
      ctx.strokeStyle = '#2456c9'; ctx.lineWidth = 2; ctx.beginPath();
      pts.forEach(([t, v], k) => {
        const a = (90 - t) * deg, rr = R * v / max;
        const x = cx + rr * Math.cos(a), y = cy - rr * Math.sin(a);
        k ? ctx.lineTo(x, y) : ctx.moveTo(x, y);
      });
      ctx.stroke();
      ctx.lineWidth = 1;
      // The radial scale: each ring's value, along the normal.
      ctx.fillStyle = '#555'; ctx.textAlign = 'left'; ctx.textBaseline = 'bottom';
      for (const f of [0.25, 0.5, 0.75, 1]) ctx.fillText(fmt(f * max), cx + 3, cy - R * f - 1);
      // Theta marks on the spokes.
      ctx.textAlign = 'center'; ctx.textBaseline = 'middle';
      for (const t of [-60, -30, 30, 60]) {
        const a = (90 - t) * deg;
        ctx.fillText(`${Math.abs(t)}°`, cx + (R + 14) * Math.cos(a), cy - (R + 14) * Math.sin(a));
      }
      ctx.textAlign = 'left'; ctx.textBaseline = 'alphabetic'; ctx.fillStyle = '#333';
      const inc = state.slice.inc;
      ctx.fillText(`f, 1/sr (rings: values); left: φ ${inc.phi_deg}°, right: φ ${inc.phi_deg + 180}°`, 8, 14);
      ctx.fillText('θ 90°', 4, cy + 16); ctx.fillText('0°', cx - 6, cy + 16); ctx.fillText('90°', W - 30, cy + 16);
      polar.dataset.max = String(max);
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
      invalidate();
      state.ready = false;
      state.gridLoaded = false;
      const slice = loadSlice();
      try {
        state.grid = await get(`/api/jobs/${jobId}/grid?theta_i=${inc.theta_deg}&phi_i=${inc.phi_deg}` +
                               `&n_theta=${N_THETA}&n_phi=${N_PHI}&side=${side.value}`);
      } catch (e) { toast(e.message); return; }
      if (timings.grid_ms === undefined) timings.grid_ms = performance.now() - t0;
      buildLobe();
      state.gridLoaded = true;
      drawAlbedo();
      await slice;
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
      return probe.textContent;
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
      state.hitPoint = hit.point.clone();
      const p = hit.point.clone().normalize();
      const theta = Math.acos(Math.max(-1, Math.min(1, p.z))) / deg;
      let phi = Math.atan2(p.y, p.x) / deg;
      if (phi < 0) phi += 360;
      return { theta, phi };
    };
    let hoverPending = null;
    canvas.addEventListener('mousemove', (ev) => {
      const d = state.directionAt(ev.clientX, ev.clientY);
      if (!d) { marker.visible = false; tip.hidden = true; invalidate(); return; }
      marker.position.copy(state.hitPoint);
      marker.visible = true;
      invalidate();
      const rect = canvas.getBoundingClientRect();
      const x = ev.clientX - rect.left, y = ev.clientY - rect.top;
      clearTimeout(hoverPending);
      hoverPending = setTimeout(async () => {
        const text = await showValue(d.theta, d.phi);
        if (!text) return;
        tip.textContent = text;
        tip.style.left = `${Math.min(x + 14, rect.width - 260)}px`;
        tip.style.top = `${Math.max(0, y - 34)}px`;
        tip.hidden = false;
      }, 60);
    });
    canvas.addEventListener('mouseleave', () => { marker.visible = false; tip.hidden = true; invalidate(); });
    probeBtn.addEventListener('click', () => showValue(Number(probeT.value), Number(probeP.value)));
    for (const i of [probeT, probeP]) i.addEventListener('keydown', (e) => { if (e.key === 'Enter') probeBtn.click(); });
    incSlider.addEventListener('change', loadGrid);
    incSlider.addEventListener('input', () => {
      const inc = state.describe.incident[Number(incSlider.value)];
      incOut.textContent = `θ ${inc.theta_deg}°, φ ${inc.phi_deg}°`;
    });
    wlSlider.addEventListener('input', () => {
      const b = bin();
      wlOut.textContent = b < 0 ? 'mean over bins' : `${state.describe.wavelength_nm[b]} nm`;
      wlSlider.setAttribute('aria-valuetext', wlOut.textContent);
      if (state.grid) buildLobe();
      drawPolar();
    });
    side.addEventListener('change', loadGrid);
    colouring.addEventListener('change', () => { if (state.grid) buildLobe(); });
    // For tests: the lobe alone (no guides, no labels, no colour bar), lit or flat.
    state.setLit = (on) => { lit = on; if (state.grid) buildLobe(); };
    state.setGuides = (on) => { guides.visible = on; dome.visible = on; incLine.visible = on; scaleBar.hidden = !on; invalidate(); };

    (async () => {
      try { state.describe = await get(`/api/jobs/${jobId}/describe`); } catch (e) { toast(e.message); return; }
      const d = state.describe;
      incSlider.max = d.incident.length - 1;
      // Start at the incident direction nearest 30 degrees: a lobe off the pole reads best.
      let best = 0;
      d.incident.forEach((x, i) => { if (Math.abs(x.theta_deg - 30) < Math.abs(d.incident[best].theta_deg - 30)) best = i; });
      incSlider.value = best;
      wlSlider.max = d.wavelength_nm.length;
      wlOut.textContent = 'mean over bins';
      wlSlider.setAttribute('aria-valuetext', 'mean over bins');
      timings.describe_ms = performance.now() - t0;
      invalidate();
      await loadGrid();
    })();
  }

  function unmount() {
    if (state) {
      state.stop = true;
      window.removeEventListener('resize', state.onResize);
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
    timings: () => (state ? state.timings : {}),
    setLit: (on) => state.setLit(on),
    setGuides: (on) => state.setGuides(on),
    setColouring: (mode) => { const c = document.getElementById('colouring'); c.value = mode; c.dispatchEvent(new Event('change')); },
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
