#include "mnode/http/web_page.h"

namespace dslam::mnode {
namespace {

constexpr const char* kHead = R"HTML(<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8">
<title>dslam mnode</title>
<style>
body { font: 13px/1.35 system-ui, sans-serif; margin: 0; background: #f4f5f7; color: #222; }
header { background: #263238; color: #fff; padding: 8px 14px; display: flex; gap: 18px;
         align-items: baseline; }
header h1 { font-size: 16px; margin: 0; }
#conn { margin-left: auto; font-size: 12px; opacity: .8; }
main { display: grid; grid-template-columns: minmax(420px, 1fr) minmax(420px, 1.3fr); gap: 10px;
       padding: 10px; }
section { background: #fff; border: 1px solid #dde; border-radius: 6px; padding: 8px 10px; }
h2 { font-size: 13px; margin: 0 0 6px; text-transform: uppercase; letter-spacing: .05em;
     color: #556; }
table { border-collapse: collapse; width: 100%; }
th, td { text-align: right; padding: 2px 6px; border-bottom: 1px solid #eee; white-space: nowrap; }
th:first-child, td:first-child { text-align: left; }
.swatch { display: inline-block; width: 10px; height: 10px; border-radius: 5px; margin-right: 5px; }
.online { color: #1b7f3b; } .offline { color: #a33; }
#graph { width: 100%; height: 260px; }
.edge { stroke: #99a; } .edge.merged { stroke: #1b7f3b; }
.edge-label { font-size: 11px; fill: #334; }
.vertex-label { font-size: 12px; font-weight: bold; fill: #fff; }
#merges { margin: 4px 0 0; padding-left: 18px; }
#panels { display: flex; flex-wrap: wrap; gap: 8px; }
.panel { border: 1px solid #e3e3ea; border-radius: 4px; padding: 4px; }
.panel h3 { font-size: 12px; margin: 0 0 2px; font-weight: 600; }
.map-panel { width: 360px; height: 300px; background: #fbfbfd; }
.map-panel.merged { width: 520px; height: 400px; }
#maps-box { grid-column: 2; grid-row: 1 / span 3; }
#events { height: 300px; overflow-y: auto; margin: 0; padding-left: 0; list-style: none;
          font-family: ui-monospace, monospace; font-size: 12px; }
#events li { padding: 1px 0; border-bottom: 1px solid #f2f2f2; }
#events .ev-merge { background: #e6f4ea; font-weight: bold; }
#events .ev-loop_closure { background: #eef3fd; }
.muted { color: #889; }
</style></head>
<body data-merges="0" data-updates="0">
<header><h1>dslam mnode</h1><span id="summary" class="muted">waiting for the first state</span>
<span id="conn"></span></header>
<main>
<section id="nodes-box"><h2>Nodes</h2>
<table id="nodes"><thead><tr><th>enode</th><th>link</th><th>keyframes</th><th>received</th>
<th>rate</th><th>last keyframe</th><th>maps</th></tr></thead><tbody></tbody></table></section>
<section id="maps-box"><h2>Maps, seen from above (merged maps in one frame)</h2>
<div id="panels"><span class="muted">no keyframe yet</span></div></section>
<section id="graph-box"><h2>Fusion graph (edge weight c<sub>ij</sub>)</h2>
<svg id="graph" viewBox="0 0 400 260"></svg><ul id="merges"></ul></section>
<section id="events-box"><h2>Event log</h2><ol id="events"></ol></section>
</main>
)HTML";

constexpr const char* kScript = R"JS(
const SVG = 'http://www.w3.org/2000/svg';
const COLOURS = ['#d62728', '#1f77b4', '#2ca02c', '#ff7f0e', '#9467bd', '#17becf', '#8c564b',
                 '#e377c2'];
const colour = n => COLOURS[(n - 1 + COLOURS.length) % COLOURS.length];
const owner = map => Number(String(map).split('.')[0]);
let updates = 0;

function el(tag, attrs, text) {
  const e = tag.startsWith('svg:') ? document.createElementNS(SVG, tag.slice(4))
                                   : document.createElement(tag);
  for (const [k, v] of Object.entries(attrs || {})) e.setAttribute(k, v);
  if (text !== undefined) e.textContent = text;
  return e;
}
function bytes(b) {
  if (b >= 1048576) return (b / 1048576).toFixed(1) + ' MB';
  if (b >= 1024) return (b / 1024).toFixed(1) + ' kB';
  return b.toFixed(0) + ' B';
}
function age(s) { return s < 0 ? '-' : s < 1 ? 'now' : s.toFixed(0) + ' s ago'; }

function drawNodes(state) {
  const body = document.querySelector('#nodes tbody');
  body.replaceChildren();
  for (const n of state.nodes) {
    const tr = el('tr', {class: 'node-row', 'data-node': n.node});
    const name = el('td');
    name.append(el('span', {class: 'swatch', style: 'background:' + colour(n.node)}), 'enode ' + n.node);
    tr.append(name,
              el('td', {class: n.connected ? 'online' : 'offline'}, n.connected ? 'online' : 'offline'),
              el('td', {}, n.keyframes), el('td', {}, bytes(n.bytes_received)),
              el('td', {}, bytes(n.bytes_per_s) + '/s'),
              el('td', {}, age(n.last_keyframe_age_s) +
                 (n.last_keyframe_timestamp_s >= 0 ? ' (t ' + n.last_keyframe_timestamp_s.toFixed(2) + ')' : '')),
              el('td', {}, n.maps.join(', ')));
    body.append(tr);
  }
  if (!state.nodes.length) body.append(el('tr', {}, 'no enode yet'));
}

function drawGraph(state) {
  const svg = document.getElementById('graph');
  svg.replaceChildren();
  const ids = new Set(state.nodes.map(n => n.node));
  for (const e of state.edges) { ids.add(e.a); ids.add(e.b); }
  const nodes = [...ids].sort((a, b) => a - b);
  const pos = {};
  nodes.forEach((n, i) => {
    const a = -Math.PI / 2 + 2 * Math.PI * i / Math.max(nodes.length, 1);
    pos[n] = nodes.length === 1 ? [200, 130] : [200 + 150 * Math.cos(a), 130 + 95 * Math.sin(a)];
  });
  for (const e of state.edges) {
    const [x1, y1] = pos[e.a], [x2, y2] = pos[e.b];
    const w = 1 + 7 * Math.min(1, e.weight / Math.max(1, state.merge_threshold));
    svg.append(el('svg:line', {class: 'edge' + (e.merged ? ' merged' : ''), id: 'edge-' + e.a + '-' + e.b,
                               x1, y1, x2, y2, 'stroke-width': w, 'data-weight': e.weight}));
    svg.append(el('svg:text', {class: 'edge-label', x: (x1 + x2) / 2 + 6, y: (y1 + y2) / 2 - 6},
                  'c=' + e.weight + (e.merged ? ' merged' : ' / ' + state.merge_threshold)));
  }
  for (const n of nodes) {
    const [x, y] = pos[n];
    svg.append(el('svg:circle', {class: 'vertex', id: 'vertex-' + n, cx: x, cy: y, r: 18, fill: colour(n)}));
    svg.append(el('svg:text', {class: 'vertex-label', x, y: y + 4, 'text-anchor': 'middle'}, n));
  }
  const list = document.getElementById('merges');
  list.replaceChildren(...state.merges.map(m =>
      el('li', {class: 'merge'}, 'merge ' + m.a + ' + ' + m.b + ' at ' + m.t.toFixed(2) + ' s')));
}

function drawPanels(state) {
  const box = document.getElementById('panels');
  box.replaceChildren();
  if (!state.panels.length) box.append(el('span', {class: 'muted'}, 'no keyframe yet'));
  for (const p of state.panels) {
    const div = el('div', {class: 'panel'});
    div.append(el('h3', {}, (p.merged ? 'merged maps ' : 'map ') + p.maps.join(' + ') +
                            ' (' + p.points.length + ' keyframes)'));
    const W = p.merged ? 520 : 360, H = p.merged ? 400 : 300, pad = 14;
    const svg = el('svg:svg', {class: 'map-panel' + (p.merged ? ' merged' : ''), viewBox: '0 0 ' + W + ' ' + H,
                               'data-maps': p.maps.join('+')});
    let [x0, x1, y0, y1] = [Infinity, -Infinity, Infinity, -Infinity];
    for (const [x, y] of p.points) { x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y); }
    const s = Math.min((W - 2 * pad) / Math.max(x1 - x0, 1e-9), (H - 2 * pad) / Math.max(y1 - y0, 1e-9));
    const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    const X = x => W / 2 + s * (x - cx), Y = y => H / 2 - s * (y - cy);
    const tracks = {};
    for (const [x, y, node, map] of p.points) (tracks[map] = tracks[map] || {node, pts: []}).pts.push([X(x), Y(y)]);
    for (const [map, t] of Object.entries(tracks)) {
      svg.append(el('svg:polyline', {class: 'track', 'data-map': map, fill: 'none', stroke: colour(t.node),
                                      'stroke-opacity': 0.45, 'stroke-width': 1.5,
                                      points: t.pts.map(q => q.map(v => v.toFixed(1)).join(',')).join(' ')}));
      for (const [x, y] of t.pts)
        svg.append(el('svg:circle', {class: 'kf', 'data-node': t.node, cx: x.toFixed(1), cy: y.toFixed(1), r: 3,
                                      fill: colour(t.node)}));
    }
    div.append(svg);
    box.append(div);
  }
}

function describe(e) {
  const skip = new Set(['t', 'event', 'timestamps_a', 'timestamps_b', 'pairs', 'map_a_from_map_b', 'a_from_b']);
  return Object.entries(e).filter(([k]) => !skip.has(k))
      .map(([k, v]) => k + '=' + (typeof v === 'object' ? JSON.stringify(v) : v)).join(' ');
}

function drawEvents(state) {
  const list = document.getElementById('events');
  list.replaceChildren(...state.events.slice().reverse().map(e =>
      el('li', {class: 'event ev-' + e.event}, e.t.toFixed(2).padStart(8) + ' s  ' + e.event + '  ' + describe(e))));
}

function render(state) {
  drawNodes(state);
  drawGraph(state);
  drawPanels(state);
  drawEvents(state);
  document.getElementById('summary').textContent =
      'listening on ' + state.listen + ' | up ' + state.uptime_s.toFixed(0) + ' s | ' + state.keyframes_matched +
      ' keyframes matched | merges ' + state.merges_issued + ' | loop closures ' + state.loop_closures_issued;
  document.body.dataset.merges = state.merges.length;
  document.body.dataset.updates = ++updates;
}
)JS";

constexpr const char* kLive = R"JS(
function setConn(text) { document.getElementById('conn').textContent = text; }
function connect() {
  const ws = new WebSocket((location.protocol === 'https:' ? 'wss://' : 'ws://') + location.host + '/ws');
  ws.onopen = () => setConn('live');
  ws.onmessage = m => render(JSON.parse(m.data));
  ws.onclose = () => { setConn('connection lost, retrying'); setTimeout(connect, 2000); };
}
fetch('/state.json').then(r => r.json()).then(render).catch(() => {});
connect();
</script></body></html>
)JS";

std::string Escaped(const std::string& json) {
  // Inside <script>: "</" would end it.
  std::string out;
  out.reserve(json.size());
  for (size_t i = 0; i < json.size(); ++i) {
    out += json[i];
    if (json[i] == '<' && i + 1 < json.size() && json[i + 1] == '/') out += "\\";
  }
  return out;
}

}  // namespace

const std::string& LivePage() {
  static const std::string page = std::string(kHead) + "<script>" + kScript + kLive;
  return page;
}

std::string FinalPage(const std::string& state_json) {
  return std::string(kHead) + "<script>" + kScript + "\nrender(" + Escaped(state_json) +
         ");\n"
         "document.getElementById('conn').textContent = 'final state, saved when the mnode "
         "stopped';\n"
         "</script></body></html>\n";
}

std::string TokenPage(bool wrong_token) {
  return std::string(
             "<!DOCTYPE html><html lang=\"en\"><head><meta charset=\"utf-8\"><title>dslam "
             "mnode</title>"
             "</head><body style=\"font: 14px system-ui, sans-serif; margin: 40px\">"
             "<h1 style=\"font-size: 18px\">dslam mnode</h1>"
             "<p>This mnode runs with a shared key. Enter the web token (<code>mnode --key-file "
             "FILE --web-token</code> prints it).</p>") +
         (wrong_token ? "<p style=\"color: #a33\">That token is not right.</p>" : "") +
         "<form method=\"get\" action=\"/\"><input name=\"token\" type=\"password\" size=\"40\" "
         "autofocus> <button>Open</button></form></body></html>\n";
}

}  // namespace dslam::mnode
