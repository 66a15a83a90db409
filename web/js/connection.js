/* The connection to the bridge (roslibjs over the rosbridge v2 protocol), rebuilt from
 * scratch after every close; `state.wired` holds its topics, services and action clients. */
import {$, setButtons, setConnection, setStatus} from './dom.js';
import {onPourResult} from './results.js';
import {onRack} from './serve.js';
import {state} from './state.js';

const params = new URLSearchParams(window.location.search);
export const BRIDGE_URL = params.get('bridge') ||
  `ws://${window.location.hostname || 'localhost'}:9090`;
const RECONNECT_MS = 2000;
let ros = null;

export function connect() {
  $('bridge-url').textContent = BRIDGE_URL;
  setConnection('connecting', 'secondary');
  const next = new ROSLIB.Ros();
  ros = next;
  next.on('connection', () => {
    if (next !== ros) return;
    setConnection('connected', 'success');
    setStatus(`connected to ${BRIDGE_URL}`);
    state.wired = wire(next);
    setButtons();
  });
  next.on('error', () => {
    if (next === ros) setConnection('error', 'danger');
  });
  next.on('close', () => {
    if (next !== ros) return;
    state.wired = null;
    setConnection('disconnected: retrying', 'warning');
    setButtons();
    setTimeout(connect, RECONNECT_MS);
  });
  next.connect(BRIDGE_URL);
}

function wire(connection) {
  const service = (name, serviceType) => new ROSLIB.Service({ros: connection, name,
                                                             serviceType});
  const action = (serverName, actionName) => new ROSLIB.ActionClient({ros: connection,
                                                                     serverName, actionName});
  const w = {
    pour: service('/pour', 'tams_pour/Pour'),
    humanly: service('/pourHumanly', 'tams_pour/PourHumanly'),
    gripper: service('/gripperControl', 'tams_pour/GripperControl'),
    smooth: service('/smooth', 'tams_pour/Smooth'),
    motion: service('/tams_pour/motion', 'tams_pour/GetMotion'),
    stop: service('/tams_pour/stop', 'std_srvs/Trigger'),
    show: action('/showTrajectory', 'tams_pour/ShowTrajectoryAction'),
    amount: action('/pourAmount', 'tams_pour/PourAmountAction'),
    serve: action('/serve', 'tams_pour/ServeAction'),
    rack: new ROSLIB.Topic({ros: connection, name: '/tams_pour/rack',
                            messageType: 'std_msgs/String'}),
    results: new ROSLIB.Topic({ros: connection, name: '/tams_pour/pour_result',
                               messageType: 'std_msgs/String'}),
    scale: new ROSLIB.Topic({ros: connection, name: '/glass_scale/weight',
                             messageType: 'std_msgs/Float64', throttle_rate: 100}),
  };
  w.results.subscribe((message) => onPourResult(message.data));
  w.rack.subscribe((message) => onRack(message.data));
  w.scale.subscribe((message) => {
    $('amount-scale').textContent = (message.data * 1000).toFixed(1);
  });
  return w;
}
