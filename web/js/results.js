/* The pourer's results (/tams_pour/pour_result): the reason of every call, and the report
 * of the last pour (its timeline plot and the footer). */
import {$, setStatus} from './dom.js';
import {describe, ResultLog} from './parse.js';
import {charts, line} from './plots.js';

const RESULT_WAIT_MS = 3000;        // how long a call's answer waits for its result message

export const results = new ResultLog(RESULT_WAIT_MS);

export function onPourResult(text) {
  let result;
  try {
    result = results.add(text, Date.now());
  } catch (err) {
    setStatus(`unreadable /tams_pour/pour_result: ${err}`, 'failure');
    return;
  }
  if (result.timeline) showReport(result);
}

function showReport(result) {
  const h = result.timeline.human_s;
  const r = result.timeline.robot_s;
  const end = Math.max(h[h.length - 1] || 0, r[r.length - 1] || 0);
  charts.timeline.data.datasets = [
    line(`robot, motion ${result.motion}`, h, r, '#198754'),
    line('human pace', [0, end], [0, end], '#6c757d', true),
  ];
  charts.timeline.update();
  $('pour-report').textContent = `Last pour, motion ${result.motion}: ${describe(result)}; ` +
    `executed within the limits: ${result.executed_within_limits}.`;
}
