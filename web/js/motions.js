/* The motions: /showTrajectories (the selection, its progress and table) and a motion's
 * plots (/tams_pour/motion). */
import {$, fieldValue, setButtons, setStatus} from './dom.js';
import {fieldNumber, wholeNumbers} from './parse.js';
import {showMotion} from './plots.js';
import {state} from './state.js';

const FINAL_WAIT_MS = 3000;         // how long a result waits for the final feedback
const whole = (id) => Math.round(fieldValue(id, fieldNumber));

export function showTrajectories(event) {
  event.preventDefault();
  if (!state.wired) return;
  let goalMessage;
  try {
    const ids = wholeNumbers($('show-ids').value, 'ids');
    goalMessage = {
      trajectory_ids: ids,
      configurationFilters: wholeNumbers($('show-configs').value, 'configurations'),
      filter: ids.length === 0 && $('show-filter').checked,     // ids given: exactly those
      pour_amount_min: whole('show-poured-min'), pour_amount_max: whole('show-poured-max'),
      initial_amount_min: whole('show-initial-min'),
      initial_amount_max: whole('show-initial-max'),
      min_angle: whole('show-min-angle'), skip: whole('show-skip'),
      max_distance: fieldValue('show-max-distance', fieldNumber),
    };
  } catch (err) {
    setStatus(`show trajectories: ${err.message}`, 'failure');
    return;
  }
  const goal = new ROSLIB.Goal({actionClient: state.wired.show, goalMessage});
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
    const progress = JSON.parse(feedback.task_state);
    setProgress(progress.done, progress.total);
    if (progress.stage === 'shown' || progress.stage.startsWith('error')) {
      final = progress;
      if (progress.stage === 'shown') fillTable(progress.motions);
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
    }, FINAL_WAIT_MS);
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
  state.selected = motion;
  for (const tr of $('motion-table').tBodies[0].rows) {
    tr.classList.toggle('table-primary', Number(tr.dataset.id) === motion.id);
  }
  $('selected-id').textContent = `${motion.id} (configuration ${motion.configuration}, ` +
    `${motion.poured} g of ${motion.initial} g${motion.valid ? '' : ', invalid'})`;
  setButtons();
  if (!state.wired) return;
  const request = new ROSLIB.ServiceRequest({id: motion.id, kernels: 0});
  state.wired.motion.callService(request, (r) => {
    if (!r.success) { setStatus(`motion ${motion.id}: ${r.reason}`, 'failure'); return; }
    showMotion(motion, r);
  }, (error) => setStatus(`motion ${motion.id}: ${error}`, 'failure'));
}
