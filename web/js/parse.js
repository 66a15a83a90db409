/* What the page reads from its forms and its messages: plain functions without the DOM or
 * the bridge, so that `node --test web/test` checks them (web/test/parse.test.js). */

/* Whole numbers >= 0 in `text` (spaces or commas between); throws naming `what`. */
export function wholeNumbers(text, what) {
  const items = text.split(/[\s,]+/).filter((s) => s.length);
  const values = items.map(Number);
  const bad = items.filter((s, i) => !Number.isInteger(values[i]) || values[i] < 0);
  if (bad.length) throw new Error(`${what}: not whole numbers >= 0: ${bad.join(', ')}`);
  return values;
}

/* The number in a field's `text`; throws naming the field's `label` (empty is no number). */
export function fieldNumber(text, label) {
  const value = Number(text);
  if (text.trim() === '' || !Number.isFinite(value)) throw new Error(`${label}: not a number`);
  return value;
}

/* The grams of the amount card; throws with the reason the page shows. */
export function amountGrams(text) {
  const grams = Number(text);
  if (text.trim() === '' || !(grams > 0) || !Number.isFinite(grams)) {
    throw new Error('the amount must be a positive number of grams');
  }
  return grams;
}

/* One line for a /tams_pour/pour_result message: the report of a pour, else its reason. */
export function describe(result) {
  if (result.robot_poured_g === undefined) return result.reason || '';
  return `robot poured ${result.robot_poured_g} g (the person ${result.human_poured_g} g), ` +
         `spilled ${result.robot_spilled_g} g, duration ratio ${result.duration_ratio} ` +
         `(bound ${result.duration_ratio_bound}), deviation ${result.deviation_median_mm} mm`;
}

/* The line of a /pourAmount result (its success, reason and whether the arm is still
 * on its way back). */
export function amountOutcome(result) {
  const text = `${result.success ? 'success' : 'failed'}: ${result.reason}`;
  return {text, line: text + (result.final ? '' : ' (the arm is on its way back)')};
}

/* The line of a /serve result: its success or reason, and each order's grams. */
export function serveOutcome(result) {
  const grams = (x) => (x === null || !Number.isFinite(x) ? '-' : x.toFixed(1));
  const rows = (result.rows || []).map(
    (r) => `#${r.order} ${r.slot || '-'} ${r.status} ${grams(r.poured)} of ${grams(r.amount)} g`);
  const text = result.success ? 'served' : `not served: ${result.reason}`;
  return {text, line: [text, ...rows].join('; ')};
}

/* Tilt (deg) of a pose's z axis from the vertical. */
export function tiltDegrees(orientation) {
  const q = orientation;
  const norm = q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w;
  const axisZ = 1 - 2 * (q.x * q.x + q.y * q.y) / norm;
  return Math.acos(Math.min(1, Math.max(-1, axisZ))) * 180 / Math.PI;
}

/* Speeds (m/s) of the poses' positions at the times `t` (s): central differences, zero at
 * the ends (thesis 6.4.5). */
export function speeds(poses, t) {
  return poses.map((p, i) => {
    if (i === 0 || i === poses.length - 1) return 0;
    const a = poses[i - 1].position;
    const b = poses[i + 1].position;
    return Math.hypot(b.x - a.x, b.y - a.y, b.z - a.z) / (t[i + 1] - t[i - 1]);
  });
}

/* The pourer's result messages (/tams_pour/pour_result, JSON), newest last: the reason of
 * a call is the message of its service that came after the call began. */
export class ResultLog {
  constructor(waitMs) {
    this.waitMs = waitMs;
    this.results = [];
    this.waiters = [];
  }

  /* Decode and keep a message's `text` received at `now` (ms); throws if unreadable. */
  add(text, now) {
    const result = JSON.parse(text);
    result.received = now;
    this.results.push(result);
    for (const waiter of this.waiters.splice(0)) waiter();
    return result;
  }

  find(service, since) {
    return this.results.slice().reverse().find(
      (r) => r.service === service && r.received >= since) || null;
  }

  /* A promise of the result of `service` received at or after `since` (ms), or null after
   * waitMs. */
  wait(service, since) {
    return new Promise((resolve) => {
      const found = this.find(service, since);
      if (found) { resolve(found); return; }
      const timer = setTimeout(() => resolve(this.find(service, since)), this.waitMs);
      const again = () => {
        const hit = this.find(service, since);
        if (hit) { clearTimeout(timer); resolve(hit); } else this.waiters.push(again);
      };
      this.waiters.push(again);
    });
  }
}
