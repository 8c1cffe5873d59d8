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

// Sends the newest value of each key only: while one request is in flight, later values of the same key
// replace each other, and other keys' values wait their turn. (One value for all keys dropped the last
// move of a slider when another slider moved before it was sent: the page showed a value the server never
// got, and Save wrote the older one.)
export function latestOnly(send, keyOf = () => '') {
  let busy = false;
  const next = new Map();
  const pump = async () => {
    busy = true;
    while (next.size > 0) {
      const [key, v] = next.entries().next().value;
      next.delete(key);
      try {
        await send(v);
      } catch (e) {
        window.dispatchEvent(new CustomEvent('studio-error', { detail: e.message }));
      }
    }
    busy = false;
  };
  return (v) => {
    next.set(keyOf(v), v);
    if (!busy) pump();
  };
}
