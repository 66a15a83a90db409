/* tams_pour web page (thesis 6.9): roslibjs over the rosbridge v2 protocol.
 *
 * Works against the package's bridge (launch/web.launch) and rosbridge_suite alike: only
 * topics, services, rosapi and action topics are used. ?bridge=ws://host:port overrides the
 * bridge address (default: this page's host, port 9090).
 *
 * Every call ends in the status line: the services of the thesis answer only `success`, so
 * the pourer's reason is read from /tams_pour/pour_result (JSON), which it publishes for every
 * outcome before it answers.
 */
'use strict';

const params = new URLSearchParams(window.location.search);
const BRIDGE_URL = params.get('bridge') || `ws://${window.location.hostname || 'localhost'}:9090`;
const RECONNECT_MS = 2000;
const RESULT_WAIT_MS = 3000;      // how long a pour's answer waits for its result message

const $ = (id) => document.getElementById(id);

/* ---- status line and log ------------------------------------------------------------- */

function setStatus(text, outcome) {
  const status = $('status');
  status.textContent = text;
  status.className = outcome || '';
  const item = document.createElement('li');
  item.className = 'list-group-item py-1' + (outcome === 'failure' ? ' text-danger' : '');
  item.textContent = `${new Date().toLocaleTimeString()}  ${text}`;
  $('log').prepend(item);
}

function setConnection(state, style) {
  const badge = $('connection');
  badge.textContent = state;
  badge.className = `badge bg-${style}`;
}

/* ---- connection, rebuilt from scratch after every close --------------------------------- */

let ros = null;
let wired = null;                  // the topics, services and action client of this connection

function connect() {
  $('bridge-url').textContent = BRIDGE_URL;
  setConnection('connecting', 'secondary');
  const next = new ROSLIB.Ros();
  ros = next;
  next.on('connection', () => {
    if (next !== ros) return;
    setConnection('connected', 'success');
    setStatus(`connected to ${BRIDGE_URL}`);
    wired = wire(next);
    setButtons();
  });
  next.on('error', () => {
    if (next === ros) setConnection('error', 'danger');
  });
  next.on('close', () => {
    if (next !== ros) return;
    wired = null;
    setConnection('disconnected: retrying', 'warning');
    setButtons();
    setTimeout(connect, RECONNECT_MS);
  });
  next.connect(BRIDGE_URL);
}

function wire(connection) {
  const w = {
    pour: new ROSLIB.Service({ros: connection, name: '/pour', serviceType: 'tams_pour/Pour'}),
    humanly: new ROSLIB.Service({ros: connection, name: '/pourHumanly',
                                 serviceType: 'tams_pour/PourHumanly'}),
    gripper: new ROSLIB.Service({ros: connection, name: '/gripperControl',
                                 serviceType: 'tams_pour/GripperControl'}),
    smooth: new ROSLIB.Service({ros: connection, name: '/smooth', serviceType: 'tams_pour/Smooth'}),
    motion: new ROSLIB.Service({ros: connection, name: '/tams_pour/motion',
                                serviceType: 'tams_pour/GetMotion'}),
    show: new ROSLIB.ActionClient({ros: connection, serverName: '/showTrajectory',
                                   actionName: 'tams_pour/ShowTrajectoryAction'}),
    results: new ROSLIB.Topic({ros: connection, name: '/tams_pour/pour_result',
                               messageType: 'std_msgs/String'}),
    amount: new ROSLIB.ActionClient({ros: connection, serverName: '/pourAmount',
                                     actionName: 'tams_pour/PourAmountAction'}),
    stop: new ROSLIB.Service({ros: connection, name: '/tams_pour/stop',
                              serviceType: 'std_srvs/Trigger'}),
    scale: new ROSLIB.Topic({ros: connection, name: '/glass_scale/weight',
                             messageType: 'std_msgs/Float64', throttle_rate: 100}),
  };
  w.results.subscribe((message) => onPourResult(message.data));
  w.scale.subscribe((message) => { $('amount-scale').textContent = (message.data * 1000).toFixed(1); });
  return w;
}

/* ---- /pourAmount and Stop --------------------------------------------------------------- */

let amountGoal = null;             // the running /pourAmount goal

function pourAmount(event) {
  event.preventDefault();
  if (!wired) return;
  const grams = Number($('amount-grams').value);
  if (!(grams > 0)) {
    setStatus('pour an amount: the amount must be a positive number of grams', 'failure');
    return;
  }
  const goal = new ROSLIB.Goal({actionClient: wired.amount, goalMessage: {
    glass_frame: $('amount-glass').value.trim(), amount: grams, type: $('amount-type').value,
    motion_id: -1, open_loop: false}});
  const started = Date.now();
  const chart = plots.charts.amount;
  chart.data.datasets.forEach((set) => { set.data = []; });
  chart.update('none');
  amountGoal = goal;
  $('amount-btn').disabled = true;
  $('amount-result').textContent = `pouring ${grams} g ...`;
  setStatus(`pour ${grams} g: running ...`);
  let finished = false;             // the result came: later feedback is the arm's way back
  goal.on('feedback', (f) => {
    $('amount-phase').textContent = f.phase;
    $('amount-predicted').textContent = f.predicted === null ? '-' : f.predicted.toFixed(1);
    const t = (Date.now() - started) / 1000;
    chart.data.datasets[0].data.push({x: t, y: f.poured});
    chart.data.datasets[1].data.push({x: t, y: f.predicted});
    chart.update('none');
    if (f.fault && !finished) $('amount-result').textContent = `stopping: ${f.fault}`;
  });
  goal.on('result', (r) => {
    finished = true;
    if (amountGoal === goal) amountGoal = null;
    $('amount-btn').disabled = !wired;
    const text = `${r.success ? 'success' : 'failed'}: ${r.reason}`;
    $('amount-result').textContent = text + (r.final ? '' : ' (the arm is on its way back)');
    setStatus(`pour ${grams} g: ${text}`, r.success ? 'success' : 'failure');
  });
  goal.send();
}

function stopAll() {
  if (!wired) return;
  if (amountGoal) amountGoal.cancel();
  wired.stop.callService(new ROSLIB.ServiceRequest({}), (r) => {
    setStatus(`stop: ${r.message}`, r.success ? 'success' : '');
  }, (err) => setStatus(`stop: ${err}`, 'failure'));
}

/* ---- the pourer's results ------------------------------------------------------------- */

const results = [];                // decoded /tams_pour/pour_result messages, newest last
const resultWaiters = [];

function onPourResult(text) {
  let result;
  try {
    result = JSON.parse(text);
  } catch (err) {
    setStatus(`unreadable /tams_pour/pour_result: ${err}`, 'failure');
    return;
  }
  result.received = Date.now();
  results.push(result);
  if (result.timeline) showReport(result);
  for (const waiter of resultWaiters.splice(0)) waiter();
}

/* The result message of the call started at `since`, or null after RESULT_WAIT_MS. */
function resultOf(service, since) {
  const find = () => results.slice().reverse().find(
    (r) => r.service === service && r.received >= since) || null;
  return new Promise((resolve) => {
    const found = find();
    if (found) { resolve(found); return; }
    const timer = setTimeout(() => resolve(find()), RESULT_WAIT_MS);
    const wait = () => {
      const hit = find();
      if (hit) { clearTimeout(timer); resolve(hit); } else resultWaiters.push(wait);
    };
    resultWaiters.push(wait);
  });
}

function describe(result) {
  if (result.robot_poured_g === undefined) return result.reason || '';
  return `robot poured ${result.robot_poured_g} g (the person ${result.human_poured_g} g), ` +
         `spilled ${result.robot_spilled_g} g, duration ratio ${result.duration_ratio} ` +
         `(bound ${result.duration_ratio_bound}), deviation ${result.deviation_median_mm} mm`;
}

/* Call a pourer service; the status line gets its success and the reason from the result
 * topic. */
function callPourer(label, service, name, request, button) {
  const since = Date.now();
  button.disabled = true;
  setStatus(`${label}: running ...`);
  service.callService(new ROSLIB.ServiceRequest(request), async (response) => {
    const result = await resultOf(name, since);
    const why = result ? describe(result) : 'no result message';
    setStatus(`${label}: ${response.success ? 'success' : 'failed'}${why ? ': ' + why : ''}`,
              response.success ? 'success' : 'failure');
    setButtons();
  }, (error) => {
    setStatus(`${label}: failed: ${error}`, 'failure');
    setButtons();
  });
}

/* ---- motions: selection, table, plots ------------------------------------------------- */

let motions = [];
let selected = null;

function numbers(text, what) {
  const items = text.split(/[\s,]+/).filter((s) => s.length);
  const values = items.map(Number);
  const bad = items.filter((s, i) => !Number.isInteger(values[i]) || values[i] < 0);
  if (bad.length) throw new Error(`${what}: not whole numbers >= 0: ${bad.join(', ')}`);
  return values;
}

function intField(id) {
  const value = Number($(id).value);
  if (!Number.isFinite(value)) throw new Error(`${$(id).labels[0].textContent}: not a number`);
  return Math.round(value);
}

function floatField(id) {
  const value = Number($(id).value);
  if ($(id).value === '' || !Number.isFinite(value)) {
    throw new Error(`${$(id).labels[0].textContent}: not a number`);
  }
  return value;
}

function showTrajectories(event) {
  event.preventDefault();
  if (!wired) return;
  let goalMessage;
  try {
    const ids = numbers($('show-ids').value, 'ids');
    goalMessage = {
      trajectory_ids: ids,
      configurationFilters: numbers($('show-configs').value, 'configurations'),
      filter: ids.length === 0 && $('show-filter').checked,     // ids given: exactly those
      pour_amount_min: intField('show-poured-min'), pour_amount_max: intField('show-poured-max'),
      initial_amount_min: intField('show-initial-min'),
      initial_amount_max: intField('show-initial-max'),
      min_angle: intField('show-min-angle'), skip: intField('show-skip'),
      max_distance: floatField('show-max-distance'),
    };
  } catch (err) {
    setStatus(`show trajectories: ${err.message}`, 'failure');
    return;
  }
  const goal = new ROSLIB.Goal({actionClient: wired.show, goalMessage});
  const button = $('show-btn');
  button.disabled = true;
  setProgress(0, 1);
  setStatus('show trajectories: selecting ...');
  let final = null;
  let result = null;
  const finish = () => {
    if (!result || !final) return;
    button.disabled = false;
    if (result.success && final.stage === 'shown') {
      setStatus(`show trajectories: success: ${final.motions.length} motions shown`, 'success');
    } else {
      setStatus(`show trajectories: failed: ${final.stage}`, 'failure');
    }
  };
  goal.on('feedback', (feedback) => {
    const state = JSON.parse(feedback.task_state);
    setProgress(state.done, state.total);
    if (state.stage === 'shown' || state.stage.startsWith('error')) {
      final = state;
      if (state.stage === 'shown') fillTable(state.motions);
      finish();
    }
  });
  goal.on('result', (r) => {
    result = r;
    finish();
    // the final feedback travels on its own topic; should it never come, say so
    setTimeout(() => {
      if (final) return;
      final = {stage: 'no final feedback with the selection', motions: []};
      finish();
    }, RESULT_WAIT_MS);
  });
  goal.on('timeout', () => {
    button.disabled = false;
    setStatus('show trajectories: failed: no answer from /showTrajectory', 'failure');
  });
  goal.send(120000);
}

function setProgress(done, total) {
  const share = total > 0 ? Math.round(100 * done / total) : 100;
  const bar = $('show-progress');
  bar.style.width = `${share}%`;
  bar.textContent = `${share} %`;
}

function fillTable(rows) {
  motions = rows;
  $('motion-count').textContent = rows.length;
  const body = $('motion-table').tBodies[0];
  body.replaceChildren();
  for (const m of rows) {
    const tr = document.createElement('tr');
    tr.tabIndex = 0;
    tr.dataset.id = m.id;
    for (const value of [m.id, m.configuration, m.initial, m.poured, m.duration,
                         m.valid ? 'yes' : `no (${m.failure})`]) {
      const td = document.createElement('td');
      td.textContent = value;
      tr.append(td);
    }
    tr.addEventListener('click', () => select(m));
    tr.addEventListener('keydown', (e) => {
      if (e.key === 'Enter' || e.key === ' ') { e.preventDefault(); select(m); }
      if (e.key === 'ArrowDown' && tr.nextSibling) tr.nextSibling.focus();
      if (e.key === 'ArrowUp' && tr.previousSibling) tr.previousSibling.focus();
    });
    body.append(tr);
  }
}

function select(motion) {
  selected = motion;
  for (const tr of $('motion-table').tBodies[0].rows) {
    tr.classList.toggle('table-primary', Number(tr.dataset.id) === motion.id);
  }
  $('selected-id').textContent = `${motion.id} (configuration ${motion.configuration}, ` +
    `${motion.poured} g of ${motion.initial} g${motion.valid ? '' : ', invalid'})`;
  setButtons();
  if (!wired) return;
  wired.motion.callService(new ROSLIB.ServiceRequest({id: motion.id, kernels: 0}), (r) => {
    if (!r.success) { setStatus(`motion ${motion.id}: ${r.reason}`, 'failure'); return; }
    plots.show(motion, r);
  }, (error) => setStatus(`motion ${motion.id}: ${error}`, 'failure'));
}

function setButtons() {
  $('pour-btn').disabled = !wired || selected === null;
  $('smooth-btn').disabled = !wired || !plots.poses;
  $('amount-btn').disabled = !wired || amountGoal !== null;
  for (const id of ['show-btn', 'humanly-btn', 'gripper-open', 'gripper-close', 'stop-btn']) {
    $(id).disabled = !wired;
  }
}

/* ---- plots (Chart.js): tilt, speed, top view, timeline ---------------------------------- */

const plots = {
  charts: {},
  poses: null,

  make(id, x, y, extra) {
    return new Chart($(id), {
      type: 'scatter',
      data: {datasets: []},
      options: Object.assign({
        animation: false, responsive: true, maintainAspectRatio: true,
        elements: {point: {radius: 0}, line: {borderWidth: 2}},
        scales: {x: {title: {display: true, text: x}}, y: {title: {display: true, text: y}}},
        plugins: {legend: {position: 'bottom'}},
      }, extra || {}),
    });
  },

  init() {
    this.charts.tilt = this.make('tilt-chart', 'time (s)', 'tilt (°)');
    this.charts.speed = this.make('speed-chart', 'time (s)', 'mouth speed (m/s)');
    this.charts.top = this.make('top-chart', 'x in the glass frame (m)', 'y (m)',
                                {aspectRatio: 1});
    this.charts.timeline = this.make('timeline-chart', 'human time (s)', 'robot time (s)');
    this.charts.amount = this.make('amount-chart', 'time (s)', 'g');
    this.charts.amount.data.datasets = [this.line('landed', [], [], '#198754'),
                                        this.line('predicted', [], [], '#0d6efd', true)];
  },

  line(label, xs, ys, color, dashed) {
    return {label, data: xs.map((x, i) => ({x, y: ys[i]})), showLine: true,
            borderColor: color, backgroundColor: color, borderDash: dashed ? [6, 4] : []};
  },

  show(motion, r) {
    this.poses = r.poses;
    this.time = r.time;
    $('plot-title').textContent = `${motion.id}: ${r.time.length} poses, ` +
      `${r.time[r.time.length - 1].toFixed(2)} s`;
    this.charts.tilt.data.datasets = [this.line('person', r.time, r.tilt, '#0d6efd')];
    this.charts.speed.data.datasets = [this.line('person', r.time, r.speed, '#0d6efd')];
    const x = r.poses.map((p) => p.position.x);
    const y = r.poses.map((p) => p.position.y);
    const circle = [...Array(73).keys()].map((i) => i * 2 * Math.PI / 72);
    const reach = Math.max(r.glass_radius * 2, ...x.map(Math.abs), ...y.map(Math.abs)) * 1.1;
    this.charts.top.data.datasets = [
      this.line('mouth', x, y, '#0d6efd'),
      this.line('glass', circle.map((a) => r.glass_radius * Math.cos(a)),
                circle.map((a) => r.glass_radius * Math.sin(a)), '#6c757d'),
    ];
    Object.assign(this.charts.top.options.scales.x, {min: -reach, max: reach});
    Object.assign(this.charts.top.options.scales.y, {min: -reach, max: reach});
    for (const chart of Object.values(this.charts)) chart.update();
    setButtons();
  },

  showSmoothed(poses, kernels) {
    const tilt = poses.map((p) => {
      const q = p.orientation;
      const norm = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
      const axisZ = 1 - 2 * (q.x * q.x + q.y * q.y) / norm;
      return Math.acos(Math.min(1, Math.max(-1, axisZ))) * 180 / Math.PI;
    });
    const t = this.time;
    const speed = poses.map((p, i) => {      // central differences, zero at the ends (6.4.5)
      if (i === 0 || i === poses.length - 1) return 0;
      const a = poses[i - 1].position;
      const b = poses[i + 1].position;
      return Math.hypot(b.x - a.x, b.y - a.y, b.z - a.z) / (t[i + 1] - t[i - 1]);
    });
    const label = `smoothed, ${kernels} kernels`;
    for (const [name, values] of [['tilt', tilt], ['speed', speed]]) {
      const sets = this.charts[name].data.datasets.filter((d) => d.label === 'person');
      sets.push(this.line(label, t, values, '#fd7e14', true));
      this.charts[name].data.datasets = sets;
      this.charts[name].update();
    }
  },
};

function showReport(result) {
  const h = result.timeline.human_s;
  const r = result.timeline.robot_s;
  const end = Math.max(h[h.length - 1] || 0, r[r.length - 1] || 0);
  plots.charts.timeline.data.datasets = [
    plots.line(`robot, motion ${result.motion}`, h, r, '#198754'),
    plots.line('human pace', [0, end], [0, end], '#6c757d', true),
  ];
  plots.charts.timeline.update();
  $('pour-report').textContent = `Last pour, motion ${result.motion}: ${describe(result)}; ` +
    `executed within the limits: ${result.executed_within_limits}.`;
}

function smoothSelected() {
  if (!wired || !plots.poses) return;
  let kernels;
  try {
    kernels = intField('smooth-kernels');
  } catch (err) {
    setStatus(`smooth: ${err.message}`, 'failure');
    return;
  }
  const button = $('smooth-btn');
  button.disabled = true;
  setStatus(`smooth: ${kernels} kernels ...`);
  wired.smooth.callService(new ROSLIB.ServiceRequest({kernels, inputPoses: plots.poses}), (r) => {
    plots.showSmoothed(r.outputPoses, kernels);
    setStatus(`smooth: success: ${r.outputPoses.length} poses with ${kernels} kernels`,
              'success');
    button.disabled = false;
  }, (error) => {
    setStatus(`smooth: failed: ${error}`, 'failure');
    button.disabled = false;
  });
}

/* ---- the pourer's forms --------------------------------------------------------------- */

function pourSelected(event) {
  event.preventDefault();
  if (!wired || selected === null) return;
  let parameters;
  try {
    parameters = ['pour-acceleration', 'pour-velocity', 'pour-distance', 'pour-tilt',
                  'pour-completion', 'pour-skip'].map(floatField);
  } catch (err) {
    setStatus(`pour: ${err.message}`, 'failure');
    return;
  }
  callPourer(`pour motion ${selected.id}`, wired.pour, '/pour',
             {id: selected.id, parameters}, $('pour-btn'));
}

function pourHumanly(event) {
  event.preventDefault();
  if (!wired) return;
  let request;
  try {
    request = {
      glassPose: {position: {x: floatField('humanly-x'), y: floatField('humanly-y'),
                             z: floatField('humanly-z')},
                  orientation: {x: 0, y: 0, z: 0, w: 1}},
      pouredAmount: floatField('humanly-poured'), initialAmount: floatField('humanly-initial'),
    };
  } catch (err) {
    setStatus(`pour humanly: ${err.message}`, 'failure');
    return;
  }
  callPourer(`pour humanly ${request.pouredAmount} g from ${request.initialAmount} g`,
             wired.humanly, '/pourHumanly', request, $('humanly-btn'));
}

function gripper(close) {
  if (!wired) return;
  callPourer(close ? 'close the gripper' : 'open the gripper', wired.gripper, '/gripperControl',
             {close}, $(close ? 'gripper-close' : 'gripper-open'));
}

/* ---- start ---------------------------------------------------------------------------- */

window.addEventListener('DOMContentLoaded', () => {
  plots.init();
  $('show-form').addEventListener('submit', showTrajectories);
  $('pour-form').addEventListener('submit', pourSelected);
  $('humanly-form').addEventListener('submit', pourHumanly);
  $('smooth-btn').addEventListener('click', smoothSelected);
  $('gripper-open').addEventListener('click', () => gripper(false));
  $('gripper-close').addEventListener('click', () => gripper(true));
  $('amount-form').addEventListener('submit', pourAmount);
  $('stop-btn').addEventListener('click', stopAll);
  setButtons();
  connect();
});
