/* The plots (Chart.js, loaded before the modules): tilt, speed, top view, timeline, amount. */
import {$, setButtons} from './dom.js';
import {speeds, tiltDegrees} from './parse.js';
import {state} from './state.js';

function make(id, x, y, extra) {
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
}

export function line(label, xs, ys, color, dashed) {
  return {label, data: xs.map((x, i) => ({x, y: ys[i]})), showLine: true,
          borderColor: color, backgroundColor: color, borderDash: dashed ? [6, 4] : []};
}

export const charts = {};
let times = null;                   // s, of the shown motion's poses

export function initPlots() {
  charts.tilt = make('tilt-chart', 'time (s)', 'tilt (°)');
  charts.speed = make('speed-chart', 'time (s)', 'mouth speed (m/s)');
  charts.top = make('top-chart', 'x in the glass frame (m)', 'y (m)', {aspectRatio: 1});
  charts.timeline = make('timeline-chart', 'human time (s)', 'robot time (s)');
  charts.amount = make('amount-chart', 'time (s)', 'g');
  charts.amount.data.datasets = [line('landed', [], [], '#198754'),
                                 line('predicted', [], [], '#0d6efd', true)];
}

/* A motion from /tams_pour/motion (its answer `r`) on the tilt, speed and top plots. */
export function showMotion(motion, r) {
  state.poses = r.poses;
  times = r.time;
  $('plot-title').textContent = `${motion.id}: ${r.time.length} poses, ` +
    `${r.time[r.time.length - 1].toFixed(2)} s`;
  charts.tilt.data.datasets = [line('person', r.time, r.tilt, '#0d6efd')];
  charts.speed.data.datasets = [line('person', r.time, r.speed, '#0d6efd')];
  const x = r.poses.map((p) => p.position.x);
  const y = r.poses.map((p) => p.position.y);
  const circle = [...Array(73).keys()].map((i) => i * 2 * Math.PI / 72);
  const reach = Math.max(r.glass_radius * 2, ...x.map(Math.abs), ...y.map(Math.abs)) * 1.1;
  charts.top.data.datasets = [
    line('mouth', x, y, '#0d6efd'),
    line('glass', circle.map((a) => r.glass_radius * Math.cos(a)),
         circle.map((a) => r.glass_radius * Math.sin(a)), '#6c757d'),
  ];
  Object.assign(charts.top.options.scales.x, {min: -reach, max: reach});
  Object.assign(charts.top.options.scales.y, {min: -reach, max: reach});
  for (const chart of Object.values(charts)) chart.update();
  setButtons();
}

/* The smoothed poses (/smooth's answer) over the person's tilt and speed. */
export function showSmoothed(poses, kernels) {
  const label = `smoothed, ${kernels} kernels`;
  const curves = [['tilt', poses.map((p) => tiltDegrees(p.orientation))],
                  ['speed', speeds(poses, times)]];
  for (const [name, values] of curves) {
    const sets = charts[name].data.datasets.filter((d) => d.label === 'person');
    sets.push(line(label, times, values, '#fd7e14', true));
    charts[name].data.datasets = sets;
    charts[name].update();
  }
}
