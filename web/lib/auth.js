// Access tokens (issue 16): a server off loopback answers /api with 401 until a token is
// sent. The first 401 opens a dialog asking for one; it is kept for the browser session
// (sessionStorage, and a SameSite=Strict session cookie so that <img> figures, downloads
// and the run event stream, which cannot send headers, carry it too), sent as
// `Authorization: Bearer` on every /api fetch, and the refused request is sent again.
// On loopback without tokens nothing here ever shows.

const KEY = 'omnisim.token';
const COOKIE = 'omnisim_token';
const nativeFetch = window.fetch.bind(window);
let asking = null;

function stored() {
  try { return sessionStorage.getItem(KEY); } catch { return null; }
}

function remember(token) {
  try {
    if (token) sessionStorage.setItem(KEY, token);
    else sessionStorage.removeItem(KEY);
  } catch { /* storage disabled: the cookie still works for this page */ }
  document.cookie = token
    ? `${COOKIE}=${encodeURIComponent(token)}; path=/; SameSite=Strict`
    : `${COOKIE}=; path=/; SameSite=Strict; max-age=0`;
}

function isApi(input) {
  const url = new URL(typeof input === 'string' ? input : input.url, location.href);
  return url.origin === location.origin && (url.pathname === '/api' || url.pathname.startsWith('/api/'));
}

function withToken(init, token) {
  if (!token) return init;
  const headers = new Headers(init.headers || {});
  if (!headers.has('Authorization')) headers.set('Authorization', `Bearer ${token}`);
  return { ...init, headers };
}

/** Asks for a token in a modal dialog; resolves to it, or null if the user cancels. */
function askToken(rejected) {
  if (asking) return asking;
  asking = new Promise((resolve) => {
    const dialog = document.createElement('dialog');
    dialog.className = 'token-dialog';
    dialog.setAttribute('aria-labelledby', 'token-title');
    const form = document.createElement('form');
    form.method = 'dialog';
    const title = document.createElement('h2');
    title.id = 'token-title';
    title.textContent = 'Access token';
    const note = document.createElement('p');
    note.textContent = rejected
      ? 'That token was not accepted. Enter an access token for this server.'
      : 'This server needs an access token. It is kept for this browser session only.';
    const label = document.createElement('label');
    label.textContent = 'Token ';
    const input = document.createElement('input');
    input.type = 'password';
    input.name = 'token';
    input.autocomplete = 'off';
    input.required = true;
    label.append(input);
    const ok = document.createElement('button');
    ok.type = 'submit';
    ok.value = 'ok';
    ok.textContent = 'Use token';
    const cancel = document.createElement('button');
    cancel.type = 'submit';
    cancel.value = 'cancel';
    cancel.formNoValidate = true;
    cancel.textContent = 'Cancel';
    form.append(title, note, label, ok, ' ', cancel);
    dialog.append(form);
    document.body.append(dialog);
    dialog.addEventListener('close', () => {
      const token = dialog.returnValue === 'ok' ? input.value.trim() : '';
      dialog.remove();
      asking = null;
      resolve(token || null);
    });
    dialog.showModal();
    input.focus();
  });
  return asking;
}

/**
 * `fetch` with the session's token on /api requests; a 401 asks for a token (again, if
 * the one given was refused; at most three times) and sends the request again.
 */
async function authFetch(input, init = {}) {
  if (!isApi(input)) return nativeFetch(input, init);
  let token = stored();
  let response = await nativeFetch(input, withToken(init, token));
  for (let tries = 0; response.status === 401 && tries < 3; tries += 1) {
    // Another request may have been given a token meanwhile.
    const current = stored();
    const next = current && current !== token ? current : await askToken(Boolean(token));
    if (!next) return response;
    remember(next);
    token = next;
    response = await nativeFetch(input, withToken(init, token));
    if (response.status === 401) remember(null);
  }
  return response;
}

if (stored()) remember(stored());
window.fetch = authFetch;
