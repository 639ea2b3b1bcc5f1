// The page of `rmplan view`: places meshes at the poses rmplan computed (every collision shape, every frame) and
// draws the charts. No kinematics here: a frame is looked up, not computed.
//
// The URL's hash sets the state, for links and for the headless test: #t=SECONDS (or t=end) shows that moment,
// paused; hide=robot,obstacles,path hides those; play starts playing.
(function () {
  'use strict';
  const data = JSON.parse(document.getElementById('rmplan-data').textContent);
  const Q = data.quantum; // poses and paths are integers in units of Q
  const plans = data.plans;
  const start = Math.min.apply(null, plans.map(p => p.times[0]));
  const end = Math.max.apply(null, plans.map(p => p.times[p.times.length - 1]));
  const hash = new URLSearchParams(location.hash.slice(1));

  const slider = document.getElementById('time');
  const clock = document.getElementById('clock');
  const playButton = document.getElementById('play');
  slider.min = start;
  slider.max = end;

  // --- Meshes -------------------------------------------------------------------------------------------------
  // Cylinders and capsules run along their local z axis (rmplan's convention); three.js builds them along y.
  function capsuleGeometry(r, length) {
    const profile = [];
    const n = 8;
    for (let i = 0; i <= n; i++) {
      const a = -Math.PI / 2 + (i / n) * (Math.PI / 2);
      profile.push(new THREE.Vector2(r * Math.cos(a), -length / 2 + r * Math.sin(a)));
    }
    for (let i = 0; i <= n; i++) {
      const a = (i / n) * (Math.PI / 2);
      profile.push(new THREE.Vector2(r * Math.cos(a), length / 2 + r * Math.sin(a)));
    }
    return new THREE.LatheBufferGeometry(profile, 24).rotateX(Math.PI / 2);
  }
  function geometry(shape, dims) {
    switch (shape) {
      case 'box': return new THREE.BoxBufferGeometry(dims[0], dims[1], dims[2]);
      case 'sphere': return new THREE.SphereBufferGeometry(dims[0], 24, 16);
      case 'cylinder': return new THREE.CylinderBufferGeometry(dims[0], dims[0], dims[1], 24).rotateX(Math.PI / 2);
      default: return capsuleGeometry(dims[0], dims[1]);
    }
  }
  function place(object, values, at) {
    object.position.set(values[at] * Q, values[at + 1] * Q, values[at + 2] * Q);
    object.quaternion.set(values[at + 3] * Q, values[at + 4] * Q, values[at + 5] * Q, values[at + 6] * Q);
  }

  const robotMaterial = new THREE.MeshLambertMaterial({ color: 0x7d8590 });
  // Muted tones, one per obstacle in turn: told apart from each other, and from the RM colours of the path.
  const obstacleMaterials = [0xd3cab8, 0x9eabb6, 0xc2a597].map(color => new THREE.MeshLambertMaterial({ color }));
  const robotGeometries = data.robot.map(s => geometry(s.shape, s.dims));
  const obstacleGeometries = data.obstacles.map(o => geometry(o.shape, o.dims));
  const sphere = new THREE.SphereBufferGeometry(data.path_radius, 12, 8);
  const materials = {};
  function flat(colour) { // unlit, so the path shows the scale's colours exactly
    return materials[colour] || (materials[colour] = new THREE.MeshBasicMaterial({ color: colour }));
  }

  const views = plans.map(plan => {
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0xf4f5f7);
    scene.add(new THREE.AmbientLight(0xffffff, 0.55));
    const sun = new THREE.DirectionalLight(0xffffff, 0.65);
    sun.position.set(1, -1.5, 2);
    scene.add(sun);
    const obstacles = new THREE.Group();
    data.obstacles.forEach((o, k) => {
      const mesh = new THREE.Mesh(obstacleGeometries[k], obstacleMaterials[k % obstacleMaterials.length]);
      place(mesh, o.pose, 0);
      obstacles.add(mesh);
    });
    const robot = new THREE.Group();
    const shapes = robotGeometries.map(g => new THREE.Mesh(g, robotMaterial));
    shapes.forEach(mesh => robot.add(mesh));
    const path = new THREE.Group();
    const points = plan.path.points;
    for (let k = 0; k < points.length / 3; k++) {
      const dot = new THREE.Mesh(sphere, flat(plan.path.colours[k]));
      dot.position.set(points[3 * k] * Q, points[3 * k + 1] * Q, points[3 * k + 2] * Q);
      path.add(dot);
    }
    const segments = plan.path.segments;
    for (let k = 0; k < segments.length / 8; k++) {
      const g = new THREE.CylinderBufferGeometry(data.path_radius, data.path_radius, segments[8 * k + 7] * Q, 12, 1, true);
      const piece = new THREE.Mesh(g.rotateX(Math.PI / 2), flat(plan.path.segment_colours[k]));
      place(piece, segments, 8 * k);
      path.add(piece);
    }
    scene.add(obstacles, robot, path);
    return { plan, scene, robot, shapes, obstacles, path };
  });

  function showFrame(view, t) {
    const p = view.plan;
    const f = p.step > 0 ? Math.min(p.frames - 1, Math.max(0, Math.round((t - p.start) / p.step))) : 0;
    const at = f * view.shapes.length * 7;
    view.shapes.forEach((mesh, k) => place(mesh, p.poses, at + 7 * k));
  }

  // --- Camera: one for all views, so that they compare; orbits the robot's workspace ---------------------------
  const canvas = document.getElementById('scene');
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 100);
  camera.up.set(0, 0, 1);
  const target = new THREE.Vector3().fromArray(data.view.target);
  // zoom 1: the sphere around the robot's motion just fits the viewport (it is loose: the shapes rarely fill it).
  const home = { azimuth: -1.2, elevation: 0.45, zoom: 0.8 };
  let orbit = Object.assign({}, home);
  const homeTarget = target.clone();
  function aim() {
    const vertical = (camera.fov * Math.PI) / 360;
    const half = Math.min(vertical, Math.atan(Math.tan(vertical) * camera.aspect));
    const distance = (orbit.zoom * data.view.radius) / Math.sin(half);
    const c = Math.cos(orbit.elevation);
    camera.position.set(c * Math.cos(orbit.azimuth), c * Math.sin(orbit.azimuth), Math.sin(orbit.elevation))
      .multiplyScalar(distance).add(target);
    camera.lookAt(target);
  }
  let drag = null;
  canvas.addEventListener('pointerdown', e => { drag = { x: e.clientX, y: e.clientY, pan: e.shiftKey || e.button === 2 }; canvas.setPointerCapture(e.pointerId); });
  canvas.addEventListener('pointerup', () => { drag = null; });
  canvas.addEventListener('contextmenu', e => e.preventDefault());
  canvas.addEventListener('pointermove', e => {
    if (!drag) return;
    const dx = e.clientX - drag.x, dy = e.clientY - drag.y;
    drag.x = e.clientX;
    drag.y = e.clientY;
    if (drag.pan) {
      const right = new THREE.Vector3().setFromMatrixColumn(camera.matrix, 0);
      const up = new THREE.Vector3().setFromMatrixColumn(camera.matrix, 1);
      const s = camera.position.distanceTo(target) / canvas.clientHeight;
      target.addScaledVector(right, -dx * s).addScaledVector(up, dy * s);
    } else {
      orbit.azimuth -= dx * 0.01;
      orbit.elevation = Math.max(-1.5, Math.min(1.5, orbit.elevation + dy * 0.01));
    }
    render();
  });
  canvas.addEventListener('wheel', e => { e.preventDefault(); orbit.zoom *= Math.exp(e.deltaY * 0.001); render(); }, { passive: false });
  canvas.addEventListener('dblclick', () => { orbit = Object.assign({}, home); target.copy(homeTarget); render(); });

  // --- Layout: one viewport per plan (a row of up to three, else a grid), each labelled with its planner --------
  const columns = plans.length <= 3 ? plans.length : Math.ceil(Math.sqrt(plans.length));
  const rows = Math.ceil(plans.length / columns);
  const labels = document.getElementById('labels');
  views.forEach((view, k) => {
    const p = view.plan;
    const label = document.createElement('div');
    label.className = 'label';
    label.style.left = (100 * (k % columns)) / columns + '%';
    label.style.top = (100 * Math.floor(k / columns)) / rows + '%';
    const swatch = document.createElement('span');
    swatch.className = 'swatch';
    swatch.style.background = p.colour;
    const name = document.createElement('b');
    name.textContent = p.planner;
    label.append(swatch, name, ` · cumulative RM ${p.cumulative_rm.toFixed(2)} kg · ${p.duration.toFixed(2)} s`);
    labels.append(label);
  });
  for (let c = 1; c < columns; c++) addDivider({ left: (100 * c) / columns + '%', top: 0, width: '1px', height: '100%' });
  for (let r = 1; r < rows; r++) addDivider({ top: (100 * r) / rows + '%', left: 0, height: '1px', width: '100%' });
  function addDivider(style) {
    const d = document.createElement('div');
    d.className = 'divider';
    Object.assign(d.style, style);
    labels.append(d);
  }

  // --- Legend: the RM colour scale ----------------------------------------------------------------------------
  document.getElementById('legend-title').textContent = data.scale.label;
  document.getElementById('legend-bar').style.background = `linear-gradient(to right, ${data.scale.stops.join(', ')})`;
  const ticks = document.getElementById('legend-ticks');
  [data.scale.min, (data.scale.min + data.scale.max) / 2, data.scale.max].forEach(v => {
    const s = document.createElement('span');
    s.textContent = v.toPrecision(3);
    ticks.append(s);
  });

  // --- Chart: RM (solid, left axis) and the ISO/TS 15066 speed ratio (dashed, right axis) over time -------------
  const chart = document.getElementById('chart');
  const regions = [...new Set(plans.filter(p => p.iso).map(p => p.iso.region))];
  function drawChart(t) {
    const dpr = window.devicePixelRatio || 1;
    const w = chart.clientWidth, h = chart.clientHeight;
    if (chart.width !== Math.round(w * dpr) || chart.height !== Math.round(h * dpr)) {
      chart.width = Math.round(w * dpr);
      chart.height = Math.round(h * dpr);
    }
    const g = chart.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    g.font = '11px sans-serif';
    const box = { left: 56, right: w - (regions.length ? 56 : 16), top: 24, bottom: h - 26 };
    const rm = plans.flatMap(p => p.rm);
    let lo = Math.min.apply(null, rm), hi = Math.max.apply(null, rm);
    const pad = Math.max(hi - lo, 1e-3) * 0.08;
    lo -= pad;
    hi += pad;
    const ratioTop = Math.max(1, ...plans.filter(p => p.iso).flatMap(p => p.iso.ratio)) * 1.08;
    const x = v => box.left + ((v - start) / Math.max(end - start, 1e-9)) * (box.right - box.left);
    const yRm = v => box.bottom - ((v - lo) / (hi - lo)) * (box.bottom - box.top);
    const yRatio = v => box.bottom - (v / ratioTop) * (box.bottom - box.top);
    g.strokeStyle = '#999';
    g.fillStyle = '#444';
    g.lineWidth = 1;
    g.strokeRect(box.left, box.top, box.right - box.left, box.bottom - box.top);
    g.textAlign = 'center';
    for (let i = 0; i <= 5; i++) {
      const v = start + (i / 5) * (end - start);
      g.fillText(v.toFixed(2), x(v), box.bottom + 13);
    }
    g.fillText('time (s)', (box.left + box.right) / 2, h - 2);
    g.textAlign = 'right';
    for (let i = 0; i <= 4; i++) {
      const v = lo + (i / 4) * (hi - lo);
      g.fillText(v.toPrecision(3), box.left - 4, yRm(v) + 4);
    }
    g.save();
    g.translate(12, (box.top + box.bottom) / 2);
    g.rotate(-Math.PI / 2);
    g.textAlign = 'center';
    g.fillText('RM (kg)', 0, 0);
    g.restore();
    if (regions.length) {
      g.textAlign = 'left';
      for (let i = 0; i <= 4; i++) {
        const v = (i / 4) * ratioTop;
        g.fillText(v.toFixed(2), box.right + 4, yRatio(v) + 4);
      }
      g.setLineDash([2, 3]);
      g.strokeStyle = '#888';
      line([[start, 1], [end, 1]], p => x(p[0]), p => yRatio(p[1]));
      g.fillText('limit', box.right - 28, yRatio(1) - 3);
    }
    plans.forEach(p => {
      g.strokeStyle = p.colour;
      g.lineWidth = 1.8;
      g.setLineDash([]);
      line(p.times.map((s, k) => [s, p.rm[k]]), q => x(q[0]), q => yRm(q[1]));
      if (p.iso) {
        g.setLineDash([6, 4]);
        line(p.times.map((s, k) => [s, p.iso.ratio[k]]), q => x(q[0]), q => yRatio(q[1]));
      }
    });
    g.setLineDash([]);
    g.lineWidth = 1;
    g.textAlign = 'left';
    let at = box.left;
    const keys = plans.map(p => [p.colour, p.planner]);
    if (regions.length) keys.push(['#444', `solid: RM · dashed: ISO/TS 15066 speed ratio (${regions.join(', ')}), right axis`]);
    keys.forEach(([colour, text]) => {
      g.fillStyle = colour;
      g.fillRect(at, 8, 10, 10);
      g.fillStyle = '#222';
      g.fillText(text, at + 14, 17);
      at += 24 + g.measureText(text).width;
    });
    g.strokeStyle = '#222';
    line([[t, 0], [t, 1]], q => x(q[0]), q => box.top + q[1] * (box.bottom - box.top));
    function line(points, px, py) {
      g.beginPath();
      points.forEach((q, k) => (k ? g.lineTo(px(q), py(q)) : g.moveTo(px(q), py(q))));
      g.stroke();
    }
  }

  // --- Time: the slider, play/pause, and the hash ---------------------------------------------------------------
  let time = start;
  function render() {
    const w = canvas.clientWidth, h = canvas.clientHeight;
    renderer.setSize(w, h, false);
    // The grid's empty cells, if any, in the page's colour.
    renderer.setScissorTest(false);
    renderer.setClearColor(0xffffff);
    renderer.clear();
    renderer.setScissorTest(true);
    const cw = w / columns, ch = h / rows;
    camera.aspect = cw / ch;
    aim();
    camera.updateProjectionMatrix();
    views.forEach((view, k) => {
      const left = (k % columns) * cw, bottom = h - (Math.floor(k / columns) + 1) * ch;
      renderer.setViewport(left, bottom, cw, ch);
      renderer.setScissor(left, bottom, cw, ch);
      renderer.render(view.scene, camera);
    });
    drawChart(time);
  }
  function setTime(t) {
    time = Math.min(end, Math.max(start, t));
    slider.value = time;
    clock.textContent = `t = ${time.toFixed(2)} / ${end.toFixed(2)} s`;
    views.forEach(view => showFrame(view, time));
    render();
  }
  // Playing runs in real time and rests half a second at the end before it starts again.
  let playing = false, last = null, playhead = start;
  function play(on) {
    playing = on;
    last = null;
    playhead = time >= end ? start : time;
    playButton.textContent = on ? 'Pause' : 'Play';
  }
  function tick(now) {
    if (playing) {
      if (last !== null) {
        playhead += (now - last) / 1000;
        if (playhead > end + 0.5) playhead = start;
        setTime(playhead);
      }
      last = now;
    }
    requestAnimationFrame(tick);
  }
  slider.addEventListener('input', () => { play(false); setTime(parseFloat(slider.value)); });
  playButton.addEventListener('click', () => play(!playing));
  document.addEventListener('keydown', e => { if (e.key === ' ' && e.target === document.body) { e.preventDefault(); play(!playing); } });
  const hidden = (hash.get('hide') || '').split(',');
  ['robot', 'obstacles', 'path'].forEach(name => {
    const box = document.getElementById('show-' + name);
    box.checked = !hidden.includes(name);
    const apply = () => views.forEach(view => { view[name].visible = box.checked; });
    box.addEventListener('change', () => { apply(); render(); });
    apply();
  });
  window.addEventListener('resize', render);
  const t = hash.get('t');
  const asked = t === 'end' ? end : parseFloat(t);
  setTime(Number.isFinite(asked) ? asked : start);
  play(t === null || hash.has('play'));
  requestAnimationFrame(tick);
})();
