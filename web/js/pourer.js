/* The pourer's services: /pour (the selected motion), /pourHumanly, /gripperControl and
 * /smooth. Every call ends in the status line with its success and the reason. */
import {$, fieldValue, setButtons, setStatus} from './dom.js';
import {describe, fieldNumber} from './parse.js';
import {showSmoothed} from './plots.js';
import {results} from './results.js';
import {state} from './state.js';

/* Call a pourer service; the reason comes from the result topic (the services of the thesis
 * answer only `success`). */
function callPourer(label, service, name, request, button) {
  const since = Date.now();
  button.disabled = true;
  setStatus(`${label}: running ...`);
  service.callService(new ROSLIB.ServiceRequest(request), async (response) => {
    const result = await results.wait(name, since);
    const why = result ? describe(result) : 'no result message';
    setStatus(`${label}: ${response.success ? 'success' : 'failed'}${why ? ': ' + why : ''}`,
              response.success ? 'success' : 'failure');
    setButtons();
  }, (error) => {
    setStatus(`${label}: failed: ${error}`, 'failure');
    setButtons();
  });
}

export function pourSelected(event) {
  event.preventDefault();
  const {wired, selected} = state;
  if (!wired || selected === null) return;
  let parameters;
  try {
    parameters = ['pour-acceleration', 'pour-velocity', 'pour-distance', 'pour-tilt',
                  'pour-completion', 'pour-skip'].map((id) => fieldValue(id, fieldNumber));
  } catch (err) {
    setStatus(`pour: ${err.message}`, 'failure');
    return;
  }
  callPourer(`pour motion ${selected.id}`, wired.pour, '/pour',
             {id: selected.id, parameters}, $('pour-btn'));
}

export function pourHumanly(event) {
  event.preventDefault();
  if (!state.wired) return;
  let request;
  try {
    const value = (id) => fieldValue(id, fieldNumber);
    request = {
      glassPose: {position: {x: value('humanly-x'), y: value('humanly-y'),
                             z: value('humanly-z')},
                  orientation: {x: 0, y: 0, z: 0, w: 1}},
      pouredAmount: value('humanly-poured'), initialAmount: value('humanly-initial'),
    };
  } catch (err) {
    setStatus(`pour humanly: ${err.message}`, 'failure');
    return;
  }
  callPourer(`pour humanly ${request.pouredAmount} g from ${request.initialAmount} g`,
             state.wired.humanly, '/pourHumanly', request, $('humanly-btn'));
}

export function gripper(close) {
  if (!state.wired) return;
  callPourer(close ? 'close the gripper' : 'open the gripper', state.wired.gripper,
             '/gripperControl', {close}, $(close ? 'gripper-close' : 'gripper-open'));
}

export function smoothSelected() {
  if (!state.wired || !state.poses) return;
  let kernels;
  try {
    kernels = Math.round(fieldValue('smooth-kernels', fieldNumber));
  } catch (err) {
    setStatus(`smooth: ${err.message}`, 'failure');
    return;
  }
  const button = $('smooth-btn');
  button.disabled = true;
  setStatus(`smooth: ${kernels} kernels ...`);
  const request = new ROSLIB.ServiceRequest({kernels, inputPoses: state.poses});
  state.wired.smooth.callService(request, (r) => {
    showSmoothed(r.outputPoses, kernels);
    setStatus(`smooth: success: ${r.outputPoses.length} poses with ${kernels} kernels`,
              'success');
    button.disabled = false;
  }, (error) => {
    setStatus(`smooth: failed: ${error}`, 'failure');
    button.disabled = false;
  });
}
