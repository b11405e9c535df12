// grasp label: the page's logic. Rectangles are four [x, y] corners in image pixels in the Cornell
// order (corner 0 -> 1 along the opening, 1 -> 2 along the jaw), kept as the file holds them until edited.
'use strict';

const token = new URLSearchParams(location.search).get('token');
const $ = (id) => document.getElementById(id);
const canvas = $('canvas');
const ctx = canvas.getContext('2d');
const COLOURS = { pos: '#00c853', neg: '#ff1744', suggestion: '#ff9100', selected: '#2979ff' };
const HANDLE_PX = 7;  // handle radius on screen

const state = {
  images: [], index: -1, image: null, view: 'rgb',
  rects: [],          // {corners, kind: 'pos' | 'neg', origin: 'file' | 'drawn' | 'suggestion'}
  suggestions: [],    // {corners, quality, accepted}
  selected: -1, drag: null, undo: [], redo: [], dirty: false, showSuggestions: true, hasModel: false,
};

// --- the API -------------------------------------------------------------------------------------

function apiUrl(path, params = {}) {
  const q = new URLSearchParams(params);
  if (token) q.set('token', token);
  return path + '?' + q.toString();
}

async function api(path, params, options = {}) {
  const res = await fetch(apiUrl(path, params), options);
  const body = await res.json().catch(() => ({ error: res.statusText }));
  if (!res.ok) throw new Error(body.error || ('HTTP ' + res.status));
  return body;
}

function setStatus(text, isError = false) {
  $('status').textContent = text;
  $('status').className = isError ? 'error' : '';
}

// --- geometry ------------------------------------------------------------------------------------

const mid = (a, b) => [(a[0] + b[0]) / 2, (a[1] + b[1]) / 2];
const dist = (a, b) => Math.hypot(a[0] - b[0], a[1] - b[1]);

// Corners -> {cx, cy, angle (of the opening axis, screen radians), opening, jaw}.
function params(c) {
  const a = mid(c[0], c[3]), b = mid(c[1], c[2]);  // the two jaw sides
  return {
    cx: (c[0][0] + c[1][0] + c[2][0] + c[3][0]) / 4, cy: (c[0][1] + c[1][1] + c[2][1] + c[3][1]) / 4,
    angle: Math.atan2(b[1] - a[1], b[0] - a[0]), opening: dist(a, b), jaw: (dist(c[1], c[2]) + dist(c[0], c[3])) / 2,
  };
}

function cornersOf(p) {
  const ux = Math.cos(p.angle), uy = Math.sin(p.angle), nx = -uy, ny = ux, h = p.jaw / 2, o = p.opening / 2;
  const a = [p.cx - ux * o, p.cy - uy * o], b = [p.cx + ux * o, p.cy + uy * o];
  return [[a[0] - nx * h, a[1] - ny * h], [b[0] - nx * h, b[1] - ny * h], [b[0] + nx * h, b[1] + ny * h],
          [a[0] + nx * h, a[1] + ny * h]];
}

// A rectangle from one jaw side `a` to the other `b`, `jaw` wide.
function fromEnds(a, b, jaw) {
  return cornersOf({ cx: (a[0] + b[0]) / 2, cy: (a[1] + b[1]) / 2, angle: Math.atan2(b[1] - a[1], b[0] - a[0]),
                     opening: dist(a, b), jaw });
}

function inside(c, p) {  // point in a convex quadrilateral (either winding)
  let sign = 0;
  for (let k = 0; k < 4; ++k) {
    const a = c[k], b = c[(k + 1) % 4];
    const cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
    if (cross !== 0) {
      if (sign !== 0 && Math.sign(cross) !== sign) return false;
      sign = Math.sign(cross);
    }
  }
  return true;
}

// The selected rectangle's handles: its two jaw sides (ends) and the rotation knob.
function handles(c) {
  const p = params(c), nx = -Math.sin(p.angle), ny = Math.cos(p.angle), d = p.jaw / 2 + 18 / scale();
  return { a: mid(c[0], c[3]), b: mid(c[1], c[2]), rotate: [p.cx + nx * d, p.cy + ny * d] };
}

// --- editing with undo ---------------------------------------------------------------------------

function snapshot() { return JSON.stringify({ rects: state.rects, accepted: state.suggestions.map((s) => s.accepted) }); }

function restore(text) {
  const s = JSON.parse(text);
  state.rects = s.rects;
  s.accepted.forEach((a, i) => { if (state.suggestions[i]) state.suggestions[i].accepted = a; });
  state.selected = Math.min(state.selected, state.rects.length - 1);
}

function edit(change) {  // records the state before `change` for undo
  state.undo.push(snapshot());
  state.redo = [];
  change();
  markDirty(true);
}

function undo() {
  if (!state.undo.length) return;
  state.redo.push(snapshot());
  restore(state.undo.pop());
  markDirty(true);
}

function redo() {
  if (!state.redo.length) return;
  state.undo.push(snapshot());
  restore(state.redo.pop());
  markDirty(true);
}

function markDirty(d) {
  state.dirty = d;
  $('save').classList.toggle('dirty', d);
  draw();
  listRects();
}

function acceptSuggestion(i) {
  const s = state.suggestions[i];
  if (!s || s.accepted) return;
  edit(() => {
    s.accepted = true;
    state.rects.push({ corners: s.corners.map((p) => p.slice()), kind: 'pos', origin: 'suggestion' });
    state.selected = state.rects.length - 1;
  });
  setStatus('suggestion ' + (i + 1) + ' accepted (quality ' + s.quality.toFixed(2) + '): adjust it, then save');
}

function acceptBestSuggestion() {
  const i = state.suggestions.findIndex((s) => !s.accepted);
  if (i >= 0) acceptSuggestion(i);
}

function changeSelected(f) {
  if (state.selected < 0) return;
  edit(() => {
    const r = state.rects[state.selected];
    r.corners = f(params(r.corners), r);
  });
}

// --- drawing -------------------------------------------------------------------------------------

function scale() { return canvas.getBoundingClientRect().width / canvas.width || 1; }

function draw() {
  ctx.clearRect(0, 0, canvas.width, canvas.height);
  if (state.image) ctx.drawImage(state.image, 0, 0);
  const lw = 2 / scale();
  const poly = (c, colour, dashed, width = lw) => {
    ctx.beginPath();
    ctx.moveTo(c[0][0], c[0][1]);
    for (let k = 1; k < 4; ++k) ctx.lineTo(c[k][0], c[k][1]);
    ctx.closePath();
    ctx.setLineDash(dashed ? [6 / scale(), 4 / scale()] : []);
    ctx.strokeStyle = colour;
    ctx.lineWidth = width;
    ctx.stroke();
    // the jaws (the sides the gripper plates touch) thicker
    ctx.setLineDash([]);
    ctx.lineWidth = width * 2;
    ctx.beginPath();
    ctx.moveTo(c[1][0], c[1][1]); ctx.lineTo(c[2][0], c[2][1]);
    ctx.moveTo(c[3][0], c[3][1]); ctx.lineTo(c[0][0], c[0][1]);
    if (!dashed) ctx.stroke();
  };
  if (state.showSuggestions)
    state.suggestions.forEach((s, i) => {
      if (s.accepted) return;
      poly(s.corners, COLOURS.suggestion, true);
      const p = params(s.corners);
      ctx.fillStyle = COLOURS.suggestion;
      ctx.font = (12 / scale()) + 'px sans-serif';
      ctx.fillText(String(i + 1), p.cx, p.cy);
    });
  state.rects.forEach((r, i) => {
    poly(r.corners, i === state.selected ? COLOURS.selected : COLOURS[r.kind], false);
    if (r.origin === 'suggestion') {
      const p = params(r.corners);
      ctx.fillStyle = COLOURS.suggestion;
      ctx.font = 'bold ' + (11 / scale()) + 'px sans-serif';
      ctx.fillText('S', p.cx - 4 / scale(), p.cy + 4 / scale());
    }
  });
  if (state.selected >= 0) {
    const h = handles(state.rects[state.selected].corners);
    ctx.fillStyle = COLOURS.selected;
    for (const p of [h.a, h.b, h.rotate]) {
      ctx.beginPath();
      ctx.arc(p[0], p[1], HANDLE_PX / scale() / (p === h.rotate ? 1.3 : 1.8), 0, 2 * Math.PI);
      ctx.fill();
    }
  }
  if (state.drag && state.drag.mode === 'draw' && state.drag.preview) poly(state.drag.preview, COLOURS[$('kind').value], true);
}

function listRects() {
  const ul = $('rect-list');
  ul.innerHTML = '';
  state.rects.forEach((r, i) => {
    const p = params(r.corners);
    const li = document.createElement('li');
    li.textContent = (r.kind === 'pos' ? '+ ' : '− ') + 'x ' + p.cx.toFixed(0) + ' y ' + p.cy.toFixed(0) + ' open ' +
      p.opening.toFixed(0) + ' jaw ' + p.jaw.toFixed(0) + ' ' + (-p.angle * 180 / Math.PI).toFixed(0) + '°' +
      (r.origin === 'suggestion' ? ' [S]' : '');
    if (i === state.selected) li.className = 'selected';
    li.onclick = () => { state.selected = i; draw(); listRects(); };
    ul.appendChild(li);
  });
}

// --- the mouse -----------------------------------------------------------------------------------

function imagePoint(e) {
  const b = canvas.getBoundingClientRect();
  return [(e.clientX - b.left) * canvas.width / b.width, (e.clientY - b.top) * canvas.height / b.height];
}

canvas.addEventListener('mousedown', (e) => {
  if (!state.image) return;
  const p = imagePoint(e), near = HANDLE_PX / scale();
  if (state.selected >= 0) {
    const h = handles(state.rects[state.selected].corners);
    for (const which of ['a', 'b', 'rotate'])
      if (dist(p, h[which]) <= near) {
        state.drag = { mode: which === 'rotate' ? 'rotate' : 'end', end: which, before: snapshot() };
        return;
      }
  }
  for (let i = state.rects.length - 1; i >= 0; --i)
    if (inside(state.rects[i].corners, p)) {
      state.selected = i;
      state.drag = { mode: 'move', last: p, before: snapshot(), moved: false };
      draw(); listRects();
      return;
    }
  if (state.showSuggestions)
    for (let i = 0; i < state.suggestions.length; ++i)
      if (!state.suggestions[i].accepted && inside(state.suggestions[i].corners, p)) {
        acceptSuggestion(i);
        return;
      }
  state.selected = -1;
  state.drag = { mode: 'draw', start: p, preview: null };
  draw(); listRects();
});

window.addEventListener('mousemove', (e) => {
  const d = state.drag;
  if (!d) return;
  const p = imagePoint(e);
  if (d.mode === 'draw') {
    d.preview = dist(d.start, p) >= 3 ? fromEnds(d.start, p, Number($('jaw').value)) : null;
  } else {
    const r = state.rects[state.selected];
    if (d.mode === 'move') {
      const dx = p[0] - d.last[0], dy = p[1] - d.last[1];
      r.corners = r.corners.map((c) => [c[0] + dx, c[1] + dy]);
      d.last = p;
      d.moved = true;
    } else if (d.mode === 'end') {
      const h = handles(r.corners), jaw = params(r.corners).jaw;
      r.corners = d.end === 'a' ? fromEnds(p, h.b, jaw) : fromEnds(h.a, p, jaw);
      d.moved = true;
    } else if (d.mode === 'rotate') {
      const q = params(r.corners);
      q.angle = Math.atan2(p[1] - q.cy, p[0] - q.cx) - Math.PI / 2;
      r.corners = cornersOf(q);
      d.moved = true;
    }
  }
  draw();
});

window.addEventListener('mouseup', (e) => {
  const d = state.drag;
  state.drag = null;
  if (!d) return;
  if (d.mode === 'draw') {
    if (d.preview) {
      edit(() => {
        state.rects.push({ corners: d.preview, kind: $('kind').value, origin: 'drawn' });
        state.selected = state.rects.length - 1;
      });
    }
    draw();
  } else if (d.moved) {
    state.undo.push(d.before);
    state.redo = [];
    markDirty(true);
  }
});

// --- images --------------------------------------------------------------------------------------

function renderList() {
  const ol = $('image-list');
  ol.innerHTML = '';
  state.images.forEach((im, i) => {
    const li = document.createElement('li');
    li.dataset.id = im.id;
    li.className = (im.labelled ? 'labelled' : '') + (i === state.index ? ' current' : '');
    li.innerHTML = '<span class="mark"></span><span class="name"></span><span class="score"></span>';
    li.querySelector('.mark').textContent = im.labelled ? '✓' : '○';
    li.querySelector('.name').textContent = im.id;
    if (im.score !== null && im.score !== undefined) li.querySelector('.score').textContent = im.score.toFixed(2);
    li.title = im.error ? im.error : (im.positives + ' positive, ' + im.negatives + ' negative');
    li.onclick = () => openImage(i);
    ol.appendChild(li);
  });
  const labelled = state.images.filter((im) => im.labelled).length;
  $('counts').textContent = labelled + ' labelled · ' + (state.images.length - labelled) + ' unlabelled';
}

async function loadList() {
  const list = await api('/api/images');
  state.images = list.images;
  state.hasModel = list.model;
  $('order-note').textContent = list.ordered ? '(suggest order)' : '';
  renderList();
}

function loadImage(id, view) {
  return new Promise((resolve, reject) => {
    const img = new Image();
    img.onload = () => resolve(img);
    img.onerror = () => reject(new Error('cannot load the ' + view + ' image of ' + id));
    img.src = apiUrl('/api/image', { id, view });
  });
}

async function openImage(i) {
  if (i < 0 || i >= state.images.length) return;
  if (state.dirty && !confirm('Unsaved changes on ' + state.images[state.index].id + ': discard them?')) return;
  const im = state.images[i];
  document.body.dataset.state = 'loading';
  setStatus('loading ' + im.id + '…');
  try {
    const [image, labels] = await Promise.all([loadImage(im.id, state.view === 'depth' && im.depth ? 'depth' : 'rgb'),
                                               api('/api/labels', { id: im.id })]);
    state.index = i;
    state.image = image;
    canvas.width = image.naturalWidth;
    canvas.height = image.naturalHeight;
    state.rects = labels.positive.map((c) => ({ corners: c, kind: 'pos', origin: 'file' }))
      .concat(labels.negative.map((c) => ({ corners: c, kind: 'neg', origin: 'file' })));
    state.suggestions = [];
    state.selected = -1;
    state.undo = [];
    state.redo = [];
    $('image-name').textContent = im.id;
    renderList();
    markDirty(false);
    setStatus(im.id + ': ' + labels.positive.length + ' positive, ' + labels.negative.length + ' negative');
    document.body.dataset.state = 'ready';
    if (state.hasModel) loadSuggestions(im.id);
  } catch (err) {
    setStatus(err.message, true);
    document.body.dataset.state = 'error';
  }
}

async function loadSuggestions(id) {
  $('toggle-suggestions').textContent = 'suggestions…';
  try {
    const s = await api('/api/suggestions', { id });
    if (state.images[state.index].id !== id) return;
    state.suggestions = s.grasps.map((g) => ({ corners: g.corners, quality: g.quality, accepted: false }));
    document.body.dataset.suggestions = String(state.suggestions.length);
    draw();
  } catch (err) {
    setStatus('suggestions: ' + err.message, true);
  }
  $('toggle-suggestions').textContent = 'suggestions';
}

async function switchView() {
  const im = state.images[state.index];
  if (!im) return;
  if (!im.depth) { setStatus(im.id + ' has no depth image', true); return; }
  state.view = state.view === 'rgb' ? 'depth' : 'rgb';
  $('view').textContent = state.view === 'rgb' ? 'depth' : 'rgb';
  try {
    state.image = await loadImage(im.id, state.view);
    draw();
  } catch (err) {
    setStatus(err.message, true);
  }
}

async function save() {
  const im = state.images[state.index];
  if (!im) return;
  const order = state.rects.map((r, i) => i).filter((i) => state.rects[i].kind === 'pos')
    .concat(state.rects.map((r, i) => i).filter((i) => state.rects[i].kind === 'neg'));
  const body = {
    positive: order.filter((i) => state.rects[i].kind === 'pos').map((i) => state.rects[i].corners),
    negative: order.filter((i) => state.rects[i].kind === 'neg').map((i) => state.rects[i].corners),
  };
  document.body.dataset.state = 'saving';
  try {
    const written = await api('/api/labels', { id: im.id }, {
      method: 'PUT', headers: { 'Content-Type': 'application/json' }, body: JSON.stringify(body) });
    const origins = order.map((i) => state.rects[i].origin);
    state.rects = written.positive.map((c) => ({ corners: c, kind: 'pos' }))
      .concat(written.negative.map((c) => ({ corners: c, kind: 'neg' })))
      .map((r, k) => Object.assign(r, { origin: origins[k] || 'file' }));
    state.selected = -1;
    markDirty(false);
    await loadList();
    setStatus(written.removed ? im.id + ': labels removed (unlabelled again)'
      : 'saved ' + im.id + ': ' + written.positive.length + ' positive, ' + written.negative.length +
        ' negative, read back' + (written.backups.length ? ' (previous version kept as .bak)' : ''));
    document.body.dataset.state = 'saved';
  } catch (err) {
    setStatus('not saved: ' + err.message, true);
    document.body.dataset.state = 'error';
  }
}

function nextUnlabelled() {
  for (let k = 1; k <= state.images.length; ++k) {
    const i = (state.index + k) % state.images.length;
    if (!state.images[i].labelled) return openImage(i);
  }
  setStatus('every image is labelled');
}

function deleteSelected() {
  if (state.selected < 0) return;
  edit(() => { state.rects.splice(state.selected, 1); state.selected = -1; });
}

function toggleKind() {
  if (state.selected >= 0) edit(() => {
    const r = state.rects[state.selected];
    r.kind = r.kind === 'pos' ? 'neg' : 'pos';
  });
  else $('kind').value = $('kind').value === 'pos' ? 'neg' : 'pos';
}

// --- keys and buttons ----------------------------------------------------------------------------

document.addEventListener('keydown', (e) => {
  if (e.target.tagName === 'INPUT' || e.target.tagName === 'SELECT') return;
  const ctrl = e.ctrlKey || e.metaKey, k = e.key;
  const act = {
    ArrowLeft: () => openImage(state.index - 1), ArrowRight: () => openImage(state.index + 1), u: nextUnlabelled,
    Delete: deleteSelected, Backspace: deleteSelected, t: toggleKind, a: acceptBestSuggestion, d: switchView,
    h: () => { state.showSuggestions = !state.showSuggestions; draw(); },
    r: () => changeSelected((p) => cornersOf(Object.assign(p, { angle: p.angle - Math.PI / 36 }))),
    R: () => changeSelected((p) => cornersOf(Object.assign(p, { angle: p.angle + Math.PI / 36 }))),
    '[': () => changeSelected((p) => cornersOf(Object.assign(p, { jaw: Math.max(2, p.jaw - 2) }))),
    ']': () => changeSelected((p) => cornersOf(Object.assign(p, { jaw: p.jaw + 2 }))),
    Escape: () => { state.selected = -1; state.drag = null; draw(); listRects(); },
  };
  let f = null;
  if (ctrl && (k === 's' || k === 'S')) f = save;
  else if (ctrl && (k === 'z' || k === 'Z')) f = e.shiftKey ? redo : undo;
  else if (ctrl && (k === 'y' || k === 'Y')) f = redo;
  else if (!ctrl && !e.altKey) f = act[k];
  if (f) { e.preventDefault(); f(); }
});

$('prev').onclick = () => openImage(state.index - 1);
$('next').onclick = () => openImage(state.index + 1);
$('save').onclick = save;
$('undo').onclick = undo;
$('redo').onclick = redo;
$('delete').onclick = deleteSelected;
$('view').onclick = switchView;
$('toggle-suggestions').onclick = () => { state.showSuggestions = !state.showSuggestions; draw(); };
$('jaw').onchange = () => changeSelected((p) => cornersOf(Object.assign(p, { jaw: Math.max(2, Number($('jaw').value)) })));
window.addEventListener('beforeunload', (e) => { if (state.dirty) { e.preventDefault(); e.returnValue = ''; } });
window.addEventListener('resize', draw);

(async () => {
  try {
    await loadList();
    const first = state.images.findIndex((im) => !im.labelled);
    await openImage(first >= 0 && state.images.some((im) => im.rank) ? 0 : Math.max(0, first));
  } catch (err) {
    setStatus(err.message, true);
    document.body.dataset.state = 'error';
  }
})();
