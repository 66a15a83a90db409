/* What the page's parts share: the wired connection (its topics, services and action
 * clients; null while disconnected), the selected motion, the motion's poses on the plots,
 * the running /pourAmount goal, the serve's queue of orders and its running goal. */
export const state = {wired: null, selected: null, poses: null, amountGoal: null,
                      serveOrders: [], serveGoal: null};
