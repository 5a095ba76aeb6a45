// form2fit inspect: the page's four views over the JSON API of docs/INSPECT.md. No framework and
// nothing fetched from elsewhere: every request goes to the server that served this page.
'use strict';

const $ = (id) => document.getElementById(id);
const state = { status: null, scene: null, sceneInfo: null, planImages: {}, plans: {}, corr: null, corrStrip: null,
                dataset: null, dataStep: null, evalIndex: null, evalRows: [], evalSelected: null };

// ---- messages ---------------------------------------------------------------------------------
let pending = 0;
function showStatus(text, isError) {
  const s = $('status');
  s.textContent = text;
  s.className = isError ? 'error' : '';
}
function showError(where, err) {
  const text = `${where}: ${err.message || err}`;
  showStatus(text, true);
  return text;
}
function message(el, text, isError) {
  el.textContent = '';
  const div = document.createElement('div');
  div.className = 'message' + (isError ? ' error' : '');
  div.textContent = text;
  el.appendChild(div);
}

// ---- requests ---------------------------------------------------------------------------------
async function request(url) {
  pending++;
  showStatus('loading…');
  try {
    const res = await fetch(url);
    if (!res.ok) {
      let text = `${res.status} ${res.statusText}`;
      try { text = (await res.json()).error || text; } catch (e) { /* not JSON */ }
      throw new Error(text);
    }
    return res;
  } finally {
    if (--pending === 0 && $('status').className !== 'error') showStatus('');
  }
}
async function api(route, params) {
  const q = params ? '?' + new URLSearchParams(params).toString() : '';
  return (await request(`/api/${route}${q}`)).json();
}
async function image(url) {
  const blob = await (await request(url)).blob();
  return createImageBitmap(blob);
}
function imageUrl(route, params) { return `/api/${route}?` + new URLSearchParams(params).toString(); }

// ---- drawing helpers (canvas pixels are heightmap cells; rc = [row, col]) --------------------
function sizeCanvas(canvas, rows, cols) {
  if (canvas.width !== cols || canvas.height !== rows) { canvas.width = cols; canvas.height = rows; }
  const ctx = canvas.getContext('2d');
  ctx.imageSmoothingEnabled = false;
  return ctx;
}
function cellAt(canvas, event) {
  const r = canvas.getBoundingClientRect();
  return [(event.clientY - r.top) * canvas.height / r.height, (event.clientX - r.left) * canvas.width / r.width];
}
function dot(ctx, rc, radius, colour) {
  ctx.fillStyle = colour;
  ctx.beginPath(); ctx.arc(rc[1], rc[0], radius, 0, 2 * Math.PI); ctx.fill();
}
function ring(ctx, rc, radius, colour, width) {
  ctx.strokeStyle = colour; ctx.lineWidth = width || 2;
  ctx.beginPath(); ctx.arc(rc[1], rc[0], radius, 0, 2 * Math.PI); ctx.stroke();
}
function cross(ctx, rc, size, colour, width) {
  ctx.strokeStyle = colour; ctx.lineWidth = width || 2;
  ctx.beginPath();
  ctx.moveTo(rc[1] - size, rc[0]); ctx.lineTo(rc[1] + size, rc[0]);
  ctx.moveTo(rc[1], rc[0] - size); ctx.lineTo(rc[1], rc[0] + size);
  ctx.stroke();
}
function line(ctx, a, b, colour, width) {
  ctx.strokeStyle = colour; ctx.lineWidth = width || 1;
  ctx.beginPath(); ctx.moveTo(a[1], a[0]); ctx.lineTo(b[1], b[0]); ctx.stroke();
}
function xMark(ctx, rc, size, colour) {
  ctx.strokeStyle = colour; ctx.lineWidth = 2;
  ctx.beginPath();
  ctx.moveTo(rc[1] - size, rc[0] - size); ctx.lineTo(rc[1] + size, rc[0] + size);
  ctx.moveTo(rc[1] + size, rc[0] - size); ctx.lineTo(rc[1] - size, rc[0] + size);
  ctx.stroke();
}
// The turn theta (the tool's, counter-clockwise in (col, row)) as an arrow from q.
function turnArrow(ctx, q, thetaDeg, colour) {
  const t = thetaDeg * Math.PI / 180, len = 20;
  line(ctx, q, [q[0] + len * Math.sin(t), q[1] + len * Math.cos(t)], colour, 2);
}
function mask(ctx, bitmap, col0, colour) {
  // An 8-bit mask drawn as a translucent colour where it is set.
  const off = document.createElement('canvas');
  off.width = bitmap.width; off.height = bitmap.height;
  const o = off.getContext('2d');
  o.drawImage(bitmap, 0, 0);
  const px = o.getImageData(0, 0, off.width, off.height);
  for (let i = 0; i < px.data.length; i += 4) {
    const on = px.data[i] > 127;
    px.data[i] = colour[0]; px.data[i + 1] = colour[1]; px.data[i + 2] = colour[2]; px.data[i + 3] = on ? 110 : 0;
  }
  o.putImageData(px, 0, 0);
  ctx.drawImage(off, col0, 0);
}
const fmt = (v, d = 1) => (v === null || v === undefined || Number.isNaN(v)) ? '-' : Number(v).toFixed(d);
const fmtRc = (rc) => rc ? `(${fmt(rc[0])}, ${fmt(rc[1])})` : '-';

// ---- views ------------------------------------------------------------------------------------
function selectView(name) {
  for (const b of document.querySelectorAll('#tabs button')) b.classList.toggle('active', b.dataset.view === name);
  for (const v of document.querySelectorAll('.view')) v.hidden = v.id !== `view-${name}`;
  if (location.hash !== `#${name}`) history.replaceState(null, '', `#${name}`);
  const loaders = { plan: loadPlanView, correspond: loadCorrespondView, dataset: loadDatasetView, eval: loadEvalView };
  loaders[name]().catch((e) => showError(name, e));
}

async function setScene(id) {
  if (!id) throw new Error('no scene: start form2fit inspect with --heightmap DIR or --kit NAME, or open a dataset or evaluation step');
  if (state.scene === id && state.sceneInfo) return;
  state.scene = id;
  state.sceneInfo = null;
  state.plans = {};
  state.planImages = {};
  state.corr = null;
  state.corrStrip = null;
  $('scene-id').value = id;
  state.sceneInfo = await api('scene', { scene: id });
  $('scene-desc').textContent = state.sceneInfo.description;
}

// Plan: both planners side by side over the heightmap and the networks' maps.
async function loadPlanView() {
  const canvases = ['paper', 'full'];
  try {
    await setScene(state.scene || $('scene-id').value || state.status.default_scene);
  } catch (e) {
    for (const p of canvases) message($(`plan-readout-${p}`), e.message, true);
    throw e;
  }
  const scene = state.scene;
  const channel = $('plan-channel').value;
  const key = (name) => `${name}:${channel}`;
  const imgs = state.planImages;
  if (!imgs[key('bg')]) imgs[key('bg')] = await image(imageUrl('heightmap.png', { scene, channel }));
  if (!state.status.model) {
    for (const p of canvases) {
      message($(`plan-readout-${p}`), 'no model: start form2fit inspect with --model DIR to see the maps and plans', true);
      drawPlan(p);
    }
    return;
  }
  if (!imgs.suction) imgs.suction = await image(imageUrl('map.png', { scene, map: 'suction' }));
  if (!imgs.place) imgs.place = await image(imageUrl('map.png', { scene, map: 'place' }));
  await Promise.all(canvases.map(async (p) => {
    const el = $(`plan-readout-${p}`);
    try {
      if (!state.plans[p]) { message(el, 'planning…'); state.plans[p] = await api('plan', { scene, planner: p }); }
      if (state.scene !== scene) return;
      describePlan(p);
    } catch (e) {
      message(el, e.message, true);
      showError(`plan (${p})`, e);
    }
    drawPlan(p);
  }));
}

function drawPlan(planner) {
  const info = state.sceneInfo;
  if (!info) return;
  const canvas = $(`plan-canvas-${planner}`);
  const ctx = sizeCanvas(canvas, info.rows, info.cols);
  const channel = $('plan-channel').value;
  const bg = state.planImages[`bg:${channel}`];
  if (bg) ctx.drawImage(bg, 0, 0, info.cols, info.rows);
  const overlay = $('plan-overlay').value, alpha = $('plan-opacity').value / 100;
  ctx.globalAlpha = alpha;
  if ((overlay === 'both' || overlay === 'place') && state.planImages.place) ctx.drawImage(state.planImages.place, 0, 0, info.half_cols, info.rows);
  if ((overlay === 'both' || overlay === 'suction') && state.planImages.suction)
    ctx.drawImage(state.planImages.suction, info.half_cols, 0, info.cols - info.half_cols, info.rows);
  ctx.globalAlpha = 1;
  line(ctx, [0, info.half_cols], [info.rows, info.half_cols], '#888', 1);
  const plan = state.plans[planner];
  if (!plan) return;
  for (const c of plan.picks || []) dot(ctx, c.rc, 1.5, '#ffa000');
  for (const c of plan.places || []) dot(ctx, c.rc, 1.5, '#29b6f6');
  if (!plan.valid) return;
  (plan.top_pairs || []).slice(1).forEach((pr) => line(ctx, pr.p_rc, pr.q_rc, 'rgba(255,255,255,0.35)', 1));
  line(ctx, plan.p_rc, plan.q_rc, '#ffd54f', 1.5);
  ring(ctx, plan.p_rc, 6, '#ff1744', 2);
  cross(ctx, plan.q_rc, 7, '#00e676', 2);
  turnArrow(ctx, plan.q_rc, plan.theta_deg, '#00e676');
  const range = overlay === 'place' ? plan.place_range : plan.suction_range;
  if (range) { $('plan-cb-lo').textContent = '0'; $('plan-cb-hi').textContent = `1 (max ${fmt(range[1], 2)})`; }
}

function describePlan(planner) {
  const plan = state.plans[planner];
  const el = $(`plan-readout-${planner}`);
  el.textContent = '';
  if (!plan.valid) {
    message(el, `no plan: ${plan.pick_candidates} pick and ${plan.place_candidates} place candidates`, true);
    return;
  }
  el.dataset.pRc = JSON.stringify(plan.p_rc);
  el.dataset.qRc = JSON.stringify(plan.q_rc);
  el.dataset.theta = plan.theta_deg;
  el.dataset.rotation = plan.rotation_index;
  const fit = plan.pose_fit && plan.pose_fit.applied ? `applied (${plan.pose_fit.inliers}/${plan.pose_fit.matches} inliers)` : 'no';
  el.textContent =
    `pick p ${fmtRc(plan.p_rc)}  p_W (${fmt(plan.p_W_mm[0])}, ${fmt(plan.p_W_mm[1])}) mm  probability ${fmt(plan.pick_probability, 3)}\n` +
    `place q ${fmtRc(plan.q_rc)}  q_W (${fmt(plan.q_W_mm[0])}, ${fmt(plan.q_W_mm[1])}) mm  probability ${fmt(plan.place_probability, 3)}\n` +
    `turn theta ${fmt(plan.theta_deg)} deg (rotation ${plan.rotation_index}, pair's ${plan.pair_rotation_index}, +${fmt(plan.rotation_offset_bins, 2)} bin)\n` +
    `distance ${fmt(plan.distance, 4)}  half turn ${fmt(plan.half_turn_distance, 4)}  pose fit ${fit}  shape fit ${plan.shape_fit && plan.shape_fit.valid ? 'applied' : 'no'}\n` +
    `${plan.pick_candidates} picks x ${plan.place_candidates} places; networks ${fmt(plan.network_seconds * 1000, 0)} ms (once per scene), search ${fmt(plan.search_seconds * 1000, 0)} ms`;
  const table = $(`plan-pairs-${planner}`);
  table.textContent = '';
  const head = table.insertRow();
  for (const h of ['#', 'pick (row, col)', 'place (row, col)', 'rotation', 'distance']) {
    const th = document.createElement('th'); th.textContent = h; head.appendChild(th);
  }
  (plan.top_pairs || []).forEach((pr, i) => {
    const row = table.insertRow();
    for (const v of [i + 1, fmtRc(pr.p_rc), fmtRc(pr.q_rc), pr.rotation_index, fmt(pr.distance, 4)]) row.insertCell().textContent = v;
  });
}

// Correspondences: one object pixel's descriptor against the kit half at every turn.
async function loadCorrespondView() {
  await setScene(state.scene || state.status.default_scene);
  if (!state.status.model) throw new Error('no model: start form2fit inspect with --model DIR to see descriptor matches');
  $('corr-rotation').max = String((state.sceneInfo.rotations || 20) - 1);
  await drawCorrScene();
  drawCorrKit();
}

async function drawCorrScene() {
  const info = state.sceneInfo;
  const canvas = $('corr-scene');
  const ctx = sizeCanvas(canvas, info.rows, info.cols);
  const tsne = $('corr-tsne').checked;
  const key = tsne ? 'tsne' : 'bg:gray';
  if (!state.planImages[key]) {
    if (tsne) showStatus('t-SNE of the descriptors (a few seconds, once per scene)…');
    state.planImages[key] = await image(tsne ? imageUrl('tsne.png', { scene: state.scene }) : imageUrl('heightmap.png', { scene: state.scene, channel: 'gray' }));
  }
  ctx.drawImage(state.planImages[key], 0, 0, info.cols, info.rows);
  line(ctx, [0, info.half_cols], [info.rows, info.half_cols], '#888', 1);
  const c = state.corr;
  if (!c) return;
  ring(ctx, c.pick_rc, 4, '#ff1744', 2);
  const k = Number($('corr-rotation').value);
  const at = c.rotations[k];
  if (at && at.q_rc) cross(ctx, at.q_rc, 5, '#ffd54f', 2);
  if (c.best) cross(ctx, c.best.q_rc, 6, '#00e676', 2);
}

function drawCorrKit() {
  const info = state.sceneInfo, c = state.corr, canvas = $('corr-kit');
  const ctx = sizeCanvas(canvas, info.rows, info.half_cols);
  const k = Number($('corr-rotation').value);
  const r = c ? c.rotations[k] : null;
  $('corr-rotation-label').textContent = r ? `rotation ${k}: theta ${fmt(r.theta_deg)} deg` : `rotation ${k}`;
  ctx.fillStyle = '#222'; ctx.fillRect(0, 0, canvas.width, canvas.height);
  if (!c || !state.corrStrip) {
    const bg = state.planImages['bg:gray'];
    if (bg) ctx.drawImage(bg, 0, 0, info.half_cols, info.rows, 0, 0, info.half_cols, info.rows);
    return;
  }
  ctx.drawImage(state.corrStrip, k * c.image_cols, 0, c.image_cols, c.image_rows, 0, 0, info.half_cols, info.rows);
  if (r && r.q_rc) cross(ctx, r.q_rc, 5, '#ff1744', 2);
  if (c.best && c.best.rotation_index === k) ring(ctx, c.best.q_rc, 7, '#ffffff', 2);
  const strip = $('corr-strip');
  const sctx = sizeCanvas(strip, c.image_rows, c.image_cols * c.rotations.length);
  sctx.drawImage(state.corrStrip, 0, 0);
  sctx.strokeStyle = '#ff1744'; sctx.lineWidth = 2;
  sctx.strokeRect(k * c.image_cols + 1, 1, c.image_cols - 2, c.image_rows - 2);
}

async function correspondAt(rc) {
  const info = state.sceneInfo;
  if (rc[1] < info.half_cols) { showStatus('click the object half (the right half): the kit half is what it is matched against', true); return; }
  const params = { scene: state.scene, row: rc[0].toFixed(2), col: rc[1].toFixed(2), planner: $('corr-planner').value };
  const c = await api('correspond', params);
  state.corrStrip = await image(c.image);
  state.corr = c;
  $('corr-cb-lo').textContent = fmt(c.distance_range[0], 3);
  $('corr-cb-hi').textContent = fmt(c.distance_range[1], 3);
  if (c.best) $('corr-rotation').value = String(c.best.rotation_index);
  $('corr-pick').textContent = `object pixel ${fmtRc(c.pick_rc)} (network pixel centre)`;
  const best = $('corr-best');
  if (c.best) {
    best.textContent = `best match anywhere: rotation ${c.best.rotation_index} (theta ${fmt(c.best.theta_deg)} deg) at ${fmtRc(c.best.q_rc)}, distance ${fmt(c.best.distance, 4)}`;
    best.dataset.qRc = JSON.stringify(c.best.q_rc);
    best.dataset.rotation = c.best.rotation_index;
  } else {
    best.textContent = 'no match: every turn of the kit window leaves the image';
  }
  const m = c.planner_match, pm = $('corr-planner-match');
  if (m.valid) {
    pm.textContent = `${m.planner} planner with this pick: place ${fmtRc(m.q_rc)}, rotation ${m.rotation_index} (theta ${fmt(m.theta_deg)} deg), distance ${fmt(m.distance, 4)}`;
    pm.dataset.qRc = JSON.stringify(m.q_rc);
    pm.dataset.rotation = m.rotation_index;
    pm.dataset.theta = m.theta_deg;
  } else {
    pm.textContent = `${m.planner} planner with this pick: ${m.why}`;
    delete pm.dataset.qRc;
  }
  $('corr-time').textContent = `answered in ${fmt(c.seconds * 1000, 0)} ms`;
  await drawCorrScene();
  drawCorrKit();
}

// Dataset: sequences and steps, heightmaps, masks, correspondences, suction attempts, data check.
async function loadDatasetView() {
  if (!state.status.data) { message($('data-info'), 'no dataset: start form2fit inspect with --data DIR', true); return; }
  if (!state.dataset) {
    state.dataset = await api('dataset');
    const seqSel = $('data-seq');
    seqSel.textContent = '';
    for (const s of state.dataset.sequences) {
      const o = document.createElement('option');
      o.value = s.id; o.textContent = `${s.id} (${s.split}, ${s.steps.length} steps${s.complete ? '' : ', incomplete'})`;
      seqSel.appendChild(o);
    }
    fillSteps();
  }
  try {
    await showDataStep();
  } catch (e) {
    message($('data-info'), e.message, true);
    throw e;
  }
}

function fillSteps() {
  const seq = state.dataset.sequences.find((s) => String(s.id) === $('data-seq').value);
  const stepSel = $('data-step');
  stepSel.textContent = '';
  for (const k of seq ? seq.steps : []) {
    const o = document.createElement('option'); o.value = k; o.textContent = k; stepSel.appendChild(o);
  }
}

async function showDataStep() {
  const seq = $('data-seq').value, step = $('data-step').value;
  if (seq === '' || step === '') { message($('data-info'), 'this sequence has no steps on disk', true); return; }
  const s = await api('dataset/step', { seq, step });
  const [before, after, hole, object] = await Promise.all([image(s.files.before_gray), image(s.files.after_gray),
                                                           image(s.files.hole_mask), image(s.files.object_mask)]);
  state.dataStep = { s, before, after, hole, object };
  $('data-desc').textContent = `${state.dataset.path}: sequence ${s.sequence} step ${s.step} (${s.split}), folder ${s.folder}`;
  drawDataStep();
  const a = s.action;
  $('data-info').textContent =
    `pick p ${fmtRc(a.p_rc)} (kit half), place q ${fmtRc(a.q_rc)} (object half), turn theta ${fmt(a.theta_deg)} deg\n` +
    `suction attempts: ${a.failed_rc.length} failed, then sealed at p\n` +
    `hole mask ${s.hole_cells} cells, object mask ${s.object_cells} cells, ${s.correspondences} correspondences (${s.correspondences_shown.length} drawn)`;
}

function drawDataStep() {
  const d = state.dataStep;
  if (!d) return;
  const rows = d.before.height, cols = d.before.width, half = d.s.half_cols;
  const masks = $('data-masks').checked, lines = $('data-lines').checked;
  const b = sizeCanvas($('data-before'), rows, cols);
  b.drawImage(d.before, 0, 0);
  line(b, [0, half], [rows, half], '#888', 1);
  for (const f of d.s.action.failed_rc) xMark(b, f, 4, '#ff1744');
  ring(b, d.s.action.p_rc, 5, '#00e676', 2);
  const a = sizeCanvas($('data-after'), rows, cols);
  a.drawImage(d.after, 0, 0);
  line(a, [0, half], [rows, half], '#888', 1);
  if (masks) { mask(a, d.hole, 0, [41, 182, 246]); mask(a, d.object, half, [255, 160, 0]); }
  if (lines) for (const c of d.s.correspondences_shown) line(a, c.hole_rc, c.object_rc, 'rgba(0,230,118,0.45)', 1);
  ring(a, d.s.action.q_rc, 5, '#00e676', 2);
}

async function runDataCheck() {
  const el = $('data-check');
  message(el, 'checking every step (data check)…');
  const c = await api('dataset/check');
  const iou = (v) => (v === undefined || v === null) ? 'no ground truth' : fmt(v, 3);
  el.textContent =
    `data check: ${c.valid ? 'valid' : 'PROBLEMS'}; ${c.sequences} sequences (${c.incomplete_sequences} incomplete), ${c.steps} steps\n` +
    `suction: ${c.suction_successes} of ${c.suction_attempts} attempts sealed; resets by rewind ${c.resets_by_rewind}, corrections ${c.corrections}\n` +
    `label quality against the simulator's truth (${c.steps_with_truth} steps): hole mask IoU median ${iou(c.hole_mask_iou_median)}, ` +
    `object mask IoU median ${iou(c.object_mask_iou_median)}, correspondences on the object ${iou(c.correspondences_on_object)}` +
    ((c.problems || []).length ? '\n' + c.problems.slice(0, 20).join('\n') : '');
}

// Evaluation: the trials of an eval success --out run, filtered by why first placements failed.
const TURN_MODES = ['half_turn', 'other_turn', 'one_bin'];
function keepRow(filter, r) {
  switch (filter) {
    case 'failures': return r.first_placement && r.failure_mode !== 'ok';
    case 'turn': return r.first_placement && TURN_MODES.includes(r.failure_mode);
    case 'place': return r.first_placement && r.failure_mode === 'place';
    case 'seat': return r.first_placement && r.failure_mode === 'seat';
    case 'unsealed': return r.acted && !r.sealed;
    case 'planner': return r.planner_failure;
    default: return true;
  }
}

async function loadEvalView() {
  if (!state.status.eval) { message($('eval-summary'), 'no evaluation: start form2fit inspect with --eval DIR (an eval success --out folder)', true); return; }
  if (!state.evalIndex) {
    try {
      state.evalIndex = await api('eval');
    } catch (e) {
      message($('eval-summary'), e.message, true);
      throw e;
    }
    const e = state.evalIndex;
    const modes = Object.entries(e.failure_modes).map(([k, v]) => `${k} ${v}`).join(', ');
    $('eval-summary').textContent =
      `${e.path}: kit ${e.kit}, model ${e.model}, planner ${e.planner}, seed ${e.seed}, sensor ${e.sensor}, commit ${e.commit}\n` +
      `success ${fmt(e.success_rate, 3)}${e.ci95 ? ` [${fmt(e.ci95[0], 3)}, ${fmt(e.ci95[1], 3)}]` : ''} over ${e.trials.length} trials; ` +
      `first placements: ${modes}; ${e.not_sealed} actions did not seal`;
    state.evalRows = [];
    for (const t of e.trials) for (const s of t.steps) state.evalRows.push({ trial: t.trial, ...s });
  }
  fillEvalTable();
}

function fillEvalTable() {
  const filter = $('eval-filter').value;
  const table = $('eval-steps');
  table.textContent = '';
  const head = table.insertRow();
  for (const h of ['trial', 'step', 'object', 'sealed', 'first', 'result']) {
    const th = document.createElement('th'); th.textContent = h; head.appendChild(th);
  }
  const rows = state.evalRows.filter((r) => keepRow(filter, r));
  $('eval-count').textContent = `${rows.length} of ${state.evalRows.length} steps`;
  for (const r of rows) {
    const tr = table.insertRow();
    tr.dataset.trial = r.trial; tr.dataset.step = r.step;
    tr.insertCell().textContent = r.trial;
    tr.insertCell().textContent = r.step;
    tr.insertCell().textContent = r.label || (r.planner_failure ? 'planner failure' : '-');
    tr.insertCell().textContent = r.acted ? (r.sealed ? 'yes' : 'no') : '-';
    tr.insertCell().textContent = r.first_placement ? 'yes' : '';
    const res = tr.insertCell();
    res.textContent = r.first_placement ? r.failure_mode : (r.success ? 'ok' : '');
    res.className = r.first_placement ? (r.failure_mode === 'ok' ? 'good' : 'bad') : '';
    tr.addEventListener('click', () => showEvalStep(r.trial, r.step, tr).catch((e) => showError('evaluation step', e)));
  }
}

async function showEvalStep(trial, step, tr) {
  for (const row of document.querySelectorAll('#eval-steps tr.selected')) row.classList.remove('selected');
  if (tr) tr.classList.add('selected');
  const s = await api('eval/step', { trial, step });
  state.evalSelected = s;
  const detail = $('eval-detail');
  const v = s.verdict || {};
  const plan = s.plan || {};
  detail.textContent =
    `trial ${trial} step ${step}: ${s.label || 'no object moved'}; sealed ${s.sealed ? 'yes' : 'no'}` +
    `${s.first_placement ? `; first placement: ${s.failure_mode}` : ''}${s.intervention ? '; then seated by hand' : ''}\n` +
    (s.action ? `action: theta ${fmt(s.action.theta_deg)} deg, needed ${fmt(s.needed_turn_deg)} deg\n` : '') +
    (s.verdict ? `verdict: ${v.success ? 'seated' : 'not seated'}, xy error ${fmt(v.xy_error_mm)} mm, yaw error ${fmt(v.yaw_error_deg)} deg, ` +
      `tilt ${fmt(v.tilt_deg)} deg, sink ${fmt(v.sink_depth_mm)} mm\n` : '') +
    (plan.valid ? `plan: p ${fmtRc(plan.p_rc)}, q ${fmtRc(plan.q_rc)}, theta ${fmt(plan.theta_deg)} deg, distance ${fmt(plan.distance, 4)}` : '');
  $('eval-plan').disabled = !s.scene;
  const canvas = $('eval-canvas');
  if (!s.scene) {
    sizeCanvas(canvas, 10, 10).clearRect(0, 0, 10, 10);
    message(detail, detail.textContent + '\n(no heightmap recorded for this step: eval success --out DIR writes them)', false);
    return;
  }
  const bg = await image(imageUrl('heightmap.png', { scene: s.scene, channel: 'gray' }));
  const ctx = sizeCanvas(canvas, bg.height, bg.width);
  ctx.drawImage(bg, 0, 0);
  line(ctx, [0, bg.width / 2], [bg.height, bg.width / 2], '#888', 1);
  if (plan.valid) {
    line(ctx, plan.p_rc, plan.q_rc, '#ffd54f', 1.5);
    ring(ctx, plan.p_rc, 6, '#ff1744', 2);
    cross(ctx, plan.q_rc, 7, s.success ? '#00e676' : '#ff1744', 2);
    turnArrow(ctx, plan.q_rc, plan.theta_deg, '#00e676');
  }
}

// ---- start ------------------------------------------------------------------------------------
function bind() {
  for (const b of document.querySelectorAll('#tabs button')) b.addEventListener('click', () => selectView(b.dataset.view));
  const replan = () => loadPlanView().catch((e) => showError('plan', e));
  $('scene-load').addEventListener('click', () => { state.scene = $('scene-id').value.trim(); state.sceneInfo = null; replan(); });
  $('scene-new').addEventListener('click', () => {
    const m = /^sim:(\d+)$/.exec(state.scene || '');
    if (!state.status.kit) { showStatus('no simulated cell: start form2fit inspect with --kit NAME', true); return; }
    state.scene = `sim:${m ? Number(m[1]) + 1 : state.status.seed}`;
    state.sceneInfo = null;
    replan();
  });
  $('plan-channel').addEventListener('change', replan);
  for (const id of ['plan-overlay', 'plan-opacity']) $(id).addEventListener('input', () => { drawPlan('paper'); drawPlan('full'); });
  $('corr-scene').addEventListener('click', (e) => correspondAt(cellAt($('corr-scene'), e)).catch((err) => showError('correspondences', err)));
  $('corr-tsne').addEventListener('change', () => drawCorrScene().catch((e) => showError('t-SNE', e)));
  $('corr-planner').addEventListener('change', () => state.corr && correspondAt(state.corr.pick_rc).catch((e) => showError('correspondences', e)));
  $('corr-rotation').addEventListener('input', () => { drawCorrKit(); drawCorrScene().catch((e) => showError('correspondences', e)); });
  $('corr-strip').addEventListener('click', (e) => {
    if (!state.corr) return;
    const [, col] = cellAt($('corr-strip'), e);
    $('corr-rotation').value = String(Math.floor(col / state.corr.image_cols));
    drawCorrKit();
    drawCorrScene().catch((err) => showError('correspondences', err));
  });
  const dataStep = () => showDataStep().catch((e) => { message($('data-info'), e.message, true); showError('dataset', e); });
  $('data-seq').addEventListener('change', () => { fillSteps(); dataStep(); });
  $('data-step').addEventListener('change', dataStep);
  const move = (delta) => {
    const steps = $('data-step'), seqs = $('data-seq');
    if (steps.selectedIndex + delta >= 0 && steps.selectedIndex + delta < steps.options.length) {
      steps.selectedIndex += delta;
    } else if (seqs.selectedIndex + delta >= 0 && seqs.selectedIndex + delta < seqs.options.length) {
      seqs.selectedIndex += delta;
      fillSteps();
      $('data-step').selectedIndex = delta > 0 ? 0 : $('data-step').options.length - 1;
    } else {
      return;
    }
    dataStep();
  };
  $('data-prev').addEventListener('click', () => move(-1));
  $('data-next').addEventListener('click', () => move(1));
  for (const id of ['data-masks', 'data-lines']) $(id).addEventListener('change', drawDataStep);
  $('data-check-run').addEventListener('click', () => runDataCheck().catch((e) => { message($('data-check'), e.message, true); showError('data check', e); }));
  $('data-plan').addEventListener('click', () => {
    if (!state.dataStep) return;
    state.scene = state.dataStep.s.scene; state.sceneInfo = null; selectView('plan');
  });
  $('eval-filter').addEventListener('change', fillEvalTable);
  $('eval-plan').addEventListener('click', () => {
    if (!state.evalSelected || !state.evalSelected.scene) return;
    state.scene = state.evalSelected.scene; state.sceneInfo = null; selectView('plan');
  });
}

async function start() {
  bind();
  try {
    state.status = await api('status');
  } catch (e) {
    showError('status', e);
    return;
  }
  const s = state.status;
  const parts = [`form2fit ${s.version} (${s.commit})`];
  if (s.model) parts.push(`model ${s.model.path}`);
  if (s.heightmap) parts.push(`heightmap ${s.heightmap}`);
  if (s.kit) parts.push(`simulated cell: ${s.kit}, seed ${s.seed}, sensor ${s.sensor}`);
  if (s.data) parts.push(`dataset ${s.data}`);
  if (s.eval) parts.push(`evaluation ${s.eval}`);
  $('sources').textContent = parts.join(' · ');
  const fromHash = location.hash.replace('#', '');
  const first = ['plan', 'correspond', 'dataset', 'eval'].includes(fromHash) ? fromHash
    : (s.default_scene ? 'plan' : (s.eval ? 'eval' : (s.data ? 'dataset' : 'plan')));
  selectView(first);
}

document.addEventListener('DOMContentLoaded', start);
