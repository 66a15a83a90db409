/* The serve card (/serve): a queue of orders from the rack's bottles, sent as one serve; each
 * row shows its status, phase and live grams, and the result's reason on hover and below.
 * The page's Stop cancels the serve (the pour in it comes upright, the bottle goes back). */
import {$, setButtons, setStatus} from './dom.js';
import {amountGrams, serveOutcome} from './parse.js';
import {state} from './state.js';

/* The rack's slots, from the server's /tams_pour/rack (JSON), into the bottle choice. */
export function onRack(text) {
  const rack = JSON.parse(text);
  const select = $('serve-bottle');
  select.replaceChildren(...rack.slots.map((slot) => {
    const option = document.createElement('option');
    option.value = slot.name;
    option.textContent = `${slot.name}: ${slot.liquid}${slot.spout ? ' (spout)' : ''}`;
    return option;
  }));
  setButtons();
}

export function addOrder() {
  let grams;
  try {
    grams = amountGrams($('serve-grams').value);
  } catch (err) {
    setStatus(`add an order: ${err.message}`, 'failure');
    return;
  }
  state.serveOrders.push({bottle: $('serve-bottle').value, amount: grams,
                          type: $('serve-type').value});
  render();
}

export function clearOrders() {
  if (state.serveGoal) return;
  state.serveOrders = [];
  render();
}

function cell(text, id) {
  const td = document.createElement('td');
  td.textContent = text;
  if (id) td.id = id;
  return td;
}

function render() {
  $('serve-queue').replaceChildren(...state.serveOrders.map((order, k) => {
    const row = document.createElement('tr');
    row.id = `serve-row-${k}`;
    row.append(cell(String(k)), cell(order.bottle), cell(String(order.amount)), cell(order.type),
               cell('queued', `serve-status-${k}`), cell('-', `serve-phase-${k}`),
               cell('-', `serve-poured-${k}`));
    return row;
  }));
  setButtons();
}

export function serve(event) {
  event.preventDefault();
  const wired = state.wired;
  if (!wired || !state.serveOrders.length || state.serveGoal) return;
  const orders = state.serveOrders.map((o) => ({glass_frame: '', bottle: o.bottle, liquid: '',
                                                amount: o.amount, type: o.type}));
  const goal = new ROSLIB.Goal({actionClient: wired.serve, goalMessage: {orders}});
  state.serveGoal = goal;
  render();
  setButtons();
  $('serve-result').textContent = `serving ${orders.length} orders ...`;
  setStatus(`serve ${orders.length} orders: running ...`);
  goal.on('feedback', (f) => {
    if (!$(`serve-status-${f.order}`)) return;
    $(`serve-status-${f.order}`).textContent = 'serving';
    $(`serve-phase-${f.order}`).textContent = f.pour_phase ? `${f.phase}: ${f.pour_phase}`
      : f.phase;
    if (f.phase === 'pour') $(`serve-poured-${f.order}`).textContent = f.poured.toFixed(1);
  });
  goal.on('result', (r) => {
    if (state.serveGoal === goal) state.serveGoal = null;
    for (const row of r.rows || []) {
      if (!$(`serve-status-${row.order}`)) continue;
      $(`serve-status-${row.order}`).textContent = row.status;
      $(`serve-row-${row.order}`).title = row.reason;
      $(`serve-poured-${row.order}`).textContent =
        row.poured === null || !Number.isFinite(row.poured) ? '-' : row.poured.toFixed(1);
    }
    const {text, line} = serveOutcome(r);
    $('serve-result').textContent = line;
    setStatus(`serve: ${text}`, r.success ? 'success' : 'failure');
    setButtons();
  });
  goal.send();
}
