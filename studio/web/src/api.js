// The studio's HTTP API. The token arrives in the page's URL; the server also sets it as a same-site
// cookie, which covers the event stream and the frame images.
const token = new URLSearchParams(window.location.search).get('token') || '';

export async function api(path, body) {
  const res = await fetch(path, {
    method: body === undefined ? 'GET' : 'POST',
    headers: { Authorization: `Bearer ${token}`, 'Content-Type': 'application/json' },
    body: body === undefined ? undefined : JSON.stringify(body),
  });
  const json = await res.json().catch(() => ({}));
  if (!res.ok) throw new Error(json.error || `${path}: HTTP ${res.status}`);
  return json;
}

export function frameUrl(which, n) {
  return `/api/frame/${which}.png?token=${encodeURIComponent(token)}&n=${n}`;
}

export function eventsUrl() {
  return `/api/events?token=${encodeURIComponent(token)}`;
}

// Sends the newest value only: while one request is in flight, later values replace each other.
export function latestOnly(send) {
  let busy = false;
  let next = null;
  const pump = async () => {
    while (next !== null) {
      const v = next;
      next = null;
      busy = true;
      try {
        await send(v);
      } catch (e) {
        window.dispatchEvent(new CustomEvent('studio-error', { detail: e.message }));
      }
      busy = false;
    }
  };
  return (v) => {
    next = v;
    if (!busy) pump();
  };
}
