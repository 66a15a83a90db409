/* The page's elements: the status line and its log, the connection badge, the buttons. */
import {state} from './state.js';

export const $ = (id) => document.getElementById(id);

export function setStatus(text, outcome) {
  const status = $('status');
  status.textContent = text;
  status.className = outcome || '';
  const item = document.createElement('li');
  item.className = 'list-group-item py-1' + (outcome === 'failure' ? ' text-danger' : '');
  item.textContent = `${new Date().toLocaleTimeString()}  ${text}`;
  $('log').prepend(item);
}

export function setConnection(text, style) {
  const badge = $('connection');
  badge.textContent = text;
  badge.className = `badge bg-${style}`;
}

/* A field's number; throws naming its label. */
export function fieldValue(id, parse) {
  return parse($(id).value, $(id).labels[0].textContent);
}

/* Every button enabled as far as the connection, the selection and a running goal allow. */
export function setButtons() {
  const wired = state.wired;
  $('pour-btn').disabled = !wired || state.selected === null;
  $('smooth-btn').disabled = !wired || !state.poses;
  $('amount-btn').disabled = !wired || state.amountGoal !== null;
  $('serve-add').disabled = !$('serve-bottle').options.length || state.serveGoal !== null;
  $('serve-btn').disabled = !wired || !state.serveOrders.length || state.serveGoal !== null;
  $('serve-clear').disabled = state.serveGoal !== null;
  for (const id of ['show-btn', 'humanly-btn', 'gripper-open', 'gripper-close', 'stop-btn']) {
    $(id).disabled = !wired;
  }
}
