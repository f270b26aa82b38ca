// The REST client of the dashboard: every call goes through `api()`, which turns an
// error body of API.md (`{"error": {code, message, details}}`) into an `ApiError`.

export class ApiError extends Error {
  constructor(status, body) {
    const error = (body && body.error) || {};
    super(error.message || `HTTP ${status}`);
    this.name = 'ApiError';
    this.status = status;
    this.code = error.code || 'http_error';
    this.details = error.details || {};
  }
}

/**
 * `method` `url` with an optional JSON body (or a `FormData`/`Blob` sent as is).
 * Resolves to the parsed JSON (or the text for non-JSON answers).
 */
export async function api(method, url, body, { signal, headers = {} } = {}) {
  const init = { method, signal, headers: { Accept: 'application/json', ...headers } };
  if (body instanceof FormData || body instanceof Blob) {
    init.body = body;
  } else if (body !== undefined) {
    init.body = JSON.stringify(body);
    init.headers['Content-Type'] = 'application/json';
  }
  const response = await fetch(url, init);
  const type = response.headers.get('content-type') || '';
  const parsed = type.includes('json') ? await response.json().catch(() => null) : await response.text();
  if (!response.ok) throw new ApiError(response.status, typeof parsed === 'object' ? parsed : null);
  return parsed;
}

export const get = (url, options) => api('GET', url, undefined, options);
export const post = (url, body, options) => api('POST', url, body, options);
export const del = (url, options) => api('DELETE', url, undefined, options);

/**
 * Follows a run's Server-Sent Events (`progress`, then `done` / `failed` / `cancelled`).
 * `onEvent(kind, data)` gets every event; returns a function that closes the stream.
 */
export function followRun(id, onEvent) {
  const source = new EventSource(`/api/runs/${encodeURIComponent(id)}/events`);
  const handle = (kind) => (event) => {
    let data = null;
    try { data = JSON.parse(event.data); } catch { /* keep null */ }
    onEvent(kind, data);
    if (kind !== 'progress') source.close();
  };
  for (const kind of ['progress', 'done', 'failed', 'cancelled']) source.addEventListener(kind, handle(kind));
  source.onerror = () => { if (source.readyState === EventSource.CLOSED) onEvent('error', null); };
  return () => source.close();
}

/** Polls `GET url` until `isFinal(body)`; resolves to the final body. */
export async function pollUntil(url, isFinal, { signal, intervalMs = 300 } = {}) {
  for (;;) {
    const body = await get(url, { signal });
    if (isFinal(body)) return body;
    await new Promise((resolve) => setTimeout(resolve, intervalMs));
  }
}
