// Calls to the API under /api/v1 with the signed-in token. Failures become `ApiError`s
// that carry the RFC 9457 problem document the server sent (or one made up from the
// status when the body is not one).

import { token } from './session.js';

export class ApiError extends Error {
  /** `problem`: { type, title, status, detail, errors: [{ message, pointer, line, column, byte_offset, record_index }] } */
  constructor(problem) {
    super(problem.detail || problem.title || `HTTP ${problem.status}`);
    this.problem = problem;
    this.status = problem.status;
  }
}

/** Fired on `window` when the server says the token is missing, unknown or revoked. */
export const UNAUTHENTICATED = 'bearing-transfer:unauthenticated';

function authHeaders(extra = {}) {
  const headers = { ...extra };
  const secret = token();
  if (secret) headers.Authorization = `Bearer ${secret}`;
  return headers;
}

/** The problem document of a failed response (`text` is its body). */
export function problemFrom(status, statusText, contentType, text) {
  if (contentType && /json/.test(contentType)) {
    try {
      const doc = JSON.parse(text);
      if (doc && typeof doc === 'object' && ('detail' in doc || 'title' in doc)) {
        return { errors: [], ...doc, status: doc.status ?? status };
      }
    } catch { /* fall through */ }
  }
  return {
    type: 'about:blank',
    title: statusText || `HTTP ${status}`,
    status,
    detail: status === 0
      ? 'The server cannot be reached. Is it running, and is the network up?'
      : (text || '').trim().slice(0, 500) || `The server answered ${status} ${statusText}.`,
    errors: [],
  };
}

async function failure(response) {
  const text = await response.text();
  const problem = problemFrom(response.status, response.statusText,
    response.headers.get('content-type'), text);
  if (response.status === 401) window.dispatchEvent(new CustomEvent(UNAUTHENTICATED, { detail: problem }));
  return new ApiError(problem);
}

async function send(path, { method = 'GET', json, headers = {}, accept = 'application/json', signal } = {}) {
  const init = { method, headers: authHeaders({ Accept: accept, ...headers }), signal };
  if (json !== undefined) {
    init.body = JSON.stringify(json);
    init.headers['Content-Type'] = 'application/json';
  }
  let response;
  try {
    response = await fetch(path, init);
  } catch (e) {
    if (e.name === 'AbortError') throw e;
    throw new ApiError(problemFrom(0, 'Network error', null, ''));
  }
  if (!response.ok) throw await failure(response);
  return response;
}

/** GET/POST/… returning the parsed JSON body (or null for an empty one). */
export async function api(path, options = {}) {
  const response = await send(path, options);
  const text = await response.text();
  return text ? JSON.parse(text) : null;
}

/** The URL of the next page from a `Link: <URL>; rel="next"` header, if any. */
export function nextLink(header) {
  const match = /<([^>]+)>\s*;\s*rel="?next"?/.exec(header || '');
  return match ? match[1] : null;
}

/** Every item of a paged list: follows `Link: rel="next"` from page to page. */
export async function apiAll(path, options = {}) {
  const items = [];
  for (let url = path; url;) {
    const response = await send(url, options);
    const text = await response.text();
    items.push(...(text ? JSON.parse(text) : []));
    url = nextLink(response.headers.get('link'));
  }
  return items;
}

/** A response body as a Blob, with the file name the server suggests. */
export async function blob(path, accept) {
  const response = await send(path, { accept });
  const disposition = response.headers.get('content-disposition') || '';
  const match = /filename="?([^";]+)"?/i.exec(disposition);
  return { blob: await response.blob(), filename: match ? match[1] : null };
}

/** Saves what `path` returns as a file on the user's machine. */
export async function download(path, accept, fallbackName) {
  const { blob: data, filename } = await blob(path, accept);
  const url = URL.createObjectURL(data);
  const a = document.createElement('a');
  a.href = url;
  a.download = filename || fallbackName;
  document.body.appendChild(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 60_000);
}
