/* tams_pour's web page (thesis 6.9): the entry module.
 *
 * Works against the package's bridge (launch/web.launch) and rosbridge_suite alike: only
 * topics, services, rosapi and action topics are used. ?bridge=ws://host:port overrides the
 * bridge address (default: this page's host, port 9090). Every call ends in the status line:
 * the services of the thesis answer only `success`, so the pourer's reason is read from
 * /tams_pour/pour_result (JSON), which it publishes for every outcome before it answers.
 *
 * The modules: parse (forms and messages, no DOM: tested by node), state, dom, plots,
 * results, connection, and one per card: motions, pourer, amount, serve.
 */
import {pourAmount, stopAll} from './amount.js';
import {connect} from './connection.js';
import {$, setButtons} from './dom.js';
import {showTrajectories} from './motions.js';
import {initPlots} from './plots.js';
import {gripper, pourHumanly, pourSelected, smoothSelected} from './pourer.js';
import {addOrder, clearOrders, serve} from './serve.js';

initPlots();
$('show-form').addEventListener('submit', showTrajectories);
$('pour-form').addEventListener('submit', pourSelected);
$('humanly-form').addEventListener('submit', pourHumanly);
$('smooth-btn').addEventListener('click', smoothSelected);
$('gripper-open').addEventListener('click', () => gripper(false));
$('gripper-close').addEventListener('click', () => gripper(true));
$('amount-form').addEventListener('submit', pourAmount);
$('serve-form').addEventListener('submit', serve);
$('serve-add').addEventListener('click', addOrder);
$('serve-clear').addEventListener('click', clearOrders);
$('stop-btn').addEventListener('click', stopAll);
setButtons();
connect();
