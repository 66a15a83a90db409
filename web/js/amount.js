/* The amount card (/pourAmount: phase, live scale and prediction plot, the result and its
 * reason) and Stop, for /pourAmount, /serve and /pour alike (/tams_pour/stop). */
import {$, setButtons, setStatus} from './dom.js';
import {amountGrams, amountOutcome} from './parse.js';
import {charts} from './plots.js';
import {state} from './state.js';

export function pourAmount(event) {
  event.preventDefault();
  const wired = state.wired;
  if (!wired) return;
  let grams;
  try {
    grams = amountGrams($('amount-grams').value);
  } catch (err) {
    setStatus(`pour an amount: ${err.message}`, 'failure');
    return;
  }
  const goal = new ROSLIB.Goal({actionClient: wired.amount, goalMessage: {
    glass_frame: $('amount-glass').value.trim(), amount: grams, type: $('amount-type').value,
    motion_id: -1, open_loop: false}});
  const started = Date.now();
  const chart = charts.amount;
  chart.data.datasets.forEach((set) => { set.data = []; });
  chart.update('none');
  state.amountGoal = goal;
  setButtons();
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
    if (state.amountGoal === goal) state.amountGoal = null;
    setButtons();
    const {text, line} = amountOutcome(r);
    $('amount-result').textContent = line;
    setStatus(`pour ${grams} g: ${text}`, r.success ? 'success' : 'failure');
  });
  goal.send();
}

export function stopAll() {
  const wired = state.wired;
  if (!wired) return;
  if (state.amountGoal) state.amountGoal.cancel();
  if (state.serveGoal) state.serveGoal.cancel();
  wired.stop.callService(new ROSLIB.ServiceRequest({}), (r) => {
    setStatus(`stop: ${r.message}`, r.success ? 'success' : '');
  }, (err) => setStatus(`stop: ${err}`, 'failure'));
}
