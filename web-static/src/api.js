// The REST client: the token from sign-in, errors carrying the API's code and field.
let token = sessionStorage.getItem('cranio-token') || '';

export function setToken(t) {
  token = t;
  sessionStorage.setItem('cranio-token', t);
}
export function getToken() { return token; }

export class ApiError extends Error {
  constructor(status, body) {
    const e = (body && body.error) || {};
    super(e.message || `HTTP ${status}`);
    this.status = status;
    this.code = e.code;
    this.field = e.details && e.details.field;
  }
}

export async function api(method, path, body, contentType = 'application/json') {
  const headers = token ? { Authorization: `Bearer ${token}` } : {};
  let data;
  if (body instanceof ArrayBuffer || body instanceof Blob) {
    data = body;
    headers['Content-Type'] = contentType;
  } else if (body !== undefined) {
    data = JSON.stringify(body);
    headers['Content-Type'] = 'application/json';
  }
  const res = await fetch(path, { method, headers, body: data });
  const type = res.headers.get('content-type') || '';
  const parsed = type.includes('json') ? await res.json() : await res.arrayBuffer();
  if (!res.ok) throw new ApiError(res.status, parsed);
  return parsed;
}
