// Web Worker running the hec solver (hec.wasm, the same C++ modules as the CLI), so that the
// page never freezes. Messages in: {id, type: 'analyse'|'next_pose'|'check'|'fix_session'|'simulate'|'demo', ...}; out:
// {id, type: 'progress'|'done', ...}. Every answer is JSON text from the wasm API.
/* global importScripts, create_hec */
importScripts('hec.js');

const ready = create_hec();
// The page restarts a worker that fails before this.
ready.then(() => postMessage({ type: 'ready' }), () => {});

// Progress callbacks come from inside the solver; forward at most every 40 ms.
function throttled_progress(id) {
  let last = 0;
  return (stage, fraction) => {
    const now = performance.now();
    if (now - last < 40 && fraction < 1) return;
    last = now;
    postMessage({ id, type: 'progress', stage, fraction });
  };
}

function answer(hec, msg) {
  if (msg.type === 'analyse') {
    const data = hec.analyse(msg.session, JSON.stringify(msg.options || {}), throttled_progress(msg.id));
    postMessage({ id: msg.id, type: 'done', data });
  } else if (msg.type === 'next_pose') {
    postMessage({ id: msg.id, type: 'done', data: hec.next_pose(msg.session, JSON.stringify(msg.guidance || {}), JSON.stringify(msg.options || {})) });
  } else if (msg.type === 'check') {
    postMessage({ id: msg.id, type: 'done', data: hec.check(msg.stored, msg.session, JSON.stringify(msg.options || {})) });
  } else if (msg.type === 'fix_session') {
    postMessage({ id: msg.id, type: 'done', data: hec.fix_session(msg.session, JSON.stringify(msg.fix_options)) });
  } else if (msg.type === 'simulate') {
    postMessage({ id: msg.id, type: 'done', data: hec.simulate(JSON.stringify(msg.simulation)) });
  } else if (msg.type === 'demo') {
    // One sweep over the cone angle: one point per message, so the plots grow live.
    // Every method on the same simulated data (same seed) at each angle.
    for (const [k, angle] of msg.angles.entries()) {
      const sim = JSON.stringify({ ...msg.simulation, cone_half_angle_deg: angle });
      const methods = {};
      for (const method of msg.methods) methods[method] = JSON.parse(hec.demo_point(sim, JSON.stringify({ ...msg.options, method })));
      const point = JSON.stringify({ cone_half_angle_deg: angle, methods });
      postMessage({ id: msg.id, type: 'progress', stage: 'sweep', fraction: (k + 1) / msg.angles.length, point });
    }
    postMessage({ id: msg.id, type: 'done', data: '{}' });
  }
}

self.onmessage = async (event) => {
  const msg = event.data;
  let hec;
  try {
    hec = await ready;
  } catch (e) {
    postMessage({ id: msg.id, type: 'done', data: JSON.stringify({ error: `could not load hec.wasm: ${e}` }) });
    return;
  }
  try {
    answer(hec, msg);
  } catch (e) {
    // The API turns every C++ exception into {"error"}; this is a safety net for the rest.
    const what = typeof e === 'number' ? 'an uncaught C++ exception' : String(e);
    postMessage({ id: msg.id, type: 'done', data: JSON.stringify({ error: `internal error in the solver: ${what}`, kind: 'internal' }) });
  }
};
