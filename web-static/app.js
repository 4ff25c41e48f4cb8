// Placeholder UI: shows /api/v1/system and, once signed in, the plugin list. The full UI
// (planning, registration, live sessions) replaces this page.
const $ = (id) => document.getElementById(id);

async function api(path, token) {
  const headers = token ? { Authorization: `Bearer ${token}` } : {};
  const res = await fetch(path, { headers });
  const body = await res.json();
  if (!res.ok) throw new Error(body.error ? body.error.message : res.statusText);
  return body;
}

async function showSystem() {
  try {
    const s = await api('/api/v1/system');
    $('server').textContent = `${s.name} ${s.version} · API v${s.api_version}`;
    const rows = {
      Version: s.version, 'API version': s.api_version, 'Plugin ABI': s.plugin_abi,
      Uptime: `${Math.round(s.uptime_s)} s`, 'Plugins loaded': s.plugins.loaded,
      'Plugins refused': s.plugins.refused,
    };
    $('system').replaceChildren(...Object.entries(rows).flatMap(([k, v]) => {
      const dt = document.createElement('dt'); dt.textContent = k;
      const dd = document.createElement('dd'); dd.textContent = v;
      return [dt, dd];
    }));
  } catch (e) {
    $('server').textContent = `server unreachable: ${e.message}`;
  }
}

async function showPlugins(token) {
  const p = await api('/api/v1/plugins', token);
  const rows = [
    ...p.loaded.map((x) => [x.name, x.kind, x.version, 'loaded', '']),
    ...p.refused.map((x) => [x.name || x.path, '', '', `refused: ${x.reason}`, 'refused']),
  ];
  $('plugins').querySelector('tbody').replaceChildren(...rows.map((r) => {
    const tr = document.createElement('tr');
    if (r[4]) tr.className = r[4];
    for (const cell of r.slice(0, 4)) {
      const td = document.createElement('td'); td.textContent = cell; tr.append(td);
    }
    return tr;
  }));
  $('plugins').hidden = false;
}

$('login').addEventListener('submit', async (ev) => {
  ev.preventDefault();
  const token = $('token').value.trim();
  try {
    const me = await api('/api/v1/me', token);
    sessionStorage.setItem('cranio.token', token);
    $('whoami').textContent = `signed in as ${me.name} (${me.role})`;
    await showPlugins(token);
  } catch (e) {
    $('whoami').textContent = e.message;
  }
});

showSystem();
setInterval(showSystem, 5000);
const saved = sessionStorage.getItem('cranio.token');
if (saved) { $('token').value = saved; $('login').requestSubmit(); }
