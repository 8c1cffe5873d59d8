import React, { useCallback, useEffect, useMemo, useRef, useState } from 'react';
import { api, eventsUrl, frameUrl, latestOnly } from './api.js';
import HemisphereWidget, { lightToDisc, useLightDrag } from './LightWidget.jsx';
import GraphEditor from './GraphEditor.jsx';
import NodeGraph from './NodeGraph.jsx';
import PaintPanel from './PaintPanel.jsx';
import ParamField from './ParamField.jsx';

// What the end-to-end test and the benchmark read: frames shown and when.
// serverMs: [render, encode] ms of each frame announced.
const stats = (window.__studio = { framesShown: 0, framesAnnounced: 0, lastFrame: 0, shownAt: [], serverMs: [] });
const keepLast = (list, value) => {
  list.push(value);
  if (list.length > 600) list.shift();
};

// Fetched and decoded before it is shown: decode() runs off the main thread, where a decode at paint time
// would hold up the next pointer event of a drag.
async function loadImage(url) {
  const img = new Image();
  img.src = url;
  try {
    await img.decode();
  } catch {
    throw new Error(`cannot load ${url}`);
  }
  return img;
}

// Shows the newest frame. Two frames load at once at most: while one is decoded the next is already on its
// way (one at a time, a drag showed a frame per fetch-and-decode round trip); a frame announced while both
// are loading replaces any waiting one, and a load that ends after a newer frame was shown is dropped.
function useFrames() {
  const [frame, setFrame] = useState({ n: 0, sheet: null, object: null });
  const wanted = useRef(0);
  const requested = useRef(0);
  const inFlight = useRef(0);
  const latest = useRef({ sheet: 0, object: 0 });
  // The newest image loads by the frame number of the image (unchanged images are not fetched again).
  const images = useRef({ sheetN: 0, sheet: null, objectN: 0, object: null });
  const [connected, setConnected] = useState(false);
  useEffect(() => {
    const pump = () => {
      while (inFlight.current < 2 && wanted.current > requested.current) {
        const n = wanted.current;
        requested.current = n;
        const { sheet: sn, object: on } = latest.current;
        const im = images.current;
        if (!(sn && sn === im.sheetN)) Object.assign(im, { sheetN: sn, sheet: loadImage(frameUrl('sheet', n)) });
        if (!(on && on === im.objectN)) Object.assign(im, { objectN: on, object: loadImage(frameUrl('object', n)) });
        inFlight.current += 1;
        Promise.all([im.sheet, im.object])
          .then(([sheet, object]) => {
            if (n <= stats.lastFrame) return;
            stats.lastFrame = n;
            stats.framesShown += 1;
            keepLast(stats.shownAt, performance.now());
            setFrame({ n, sheet, object });
          })
          .catch(() => {
            images.current = { sheetN: 0, sheet: null, objectN: 0, object: null };  // the next frame fetches both
          })
          .finally(() => {
            inFlight.current -= 1;
            pump();
          });
      }
    };
    const es = new EventSource(eventsUrl());
    es.addEventListener('open', () => setConnected(true));
    es.addEventListener('error', () => setConnected(false));
    es.addEventListener('frame', (ev) => {
      const d = JSON.parse(ev.data);
      stats.framesAnnounced += 1;
      keepLast(stats.serverMs, [d.render_ms, d.encode_ms]);
      if (d.frame > wanted.current) {
        wanted.current = d.frame;
        latest.current = { sheet: d.sheet, object: d.object };
      }
      pump();
    });
    return () => es.close();
  }, []);
  return [frame, connected];
}

export default function App() {
  const [state, setState] = useState(null);
  const [error, setError] = useState('');
  const [light, setLight] = useState({ azimuth: -35, elevation: 35 });
  const [frame, connected] = useFrames();

  const [types, setTypes] = useState([]);
  // Answers to requests made close together (an edit's, a refresh's) can come back out of order: a graph
  // older than the one shown (by the server's revision) is not taken, or a stale refresh would bring back
  // the connection just undone and switch Redo off again.
  const keepNewest = (shown, next) => (shown && next && next.revision < shown.revision ? shown : next);
  // Parameter values sent but not yet in a state the server answered with. An answer made before the edit
  // reached the server (a refresh, another edit's) would move the slider back; each value is shown over
  // the server's until a state of the revision its request answered with (or newer) arrives: a graph's
  // revision for a served graph's nodes ('graph' entries), the studio parameters' params_revision for
  // 'material' and 'preview' ('params' entries).
  const pending = useRef(new Map());
  const paramKey = (p) => `${p.node}\u0000${p.param}`;
  const withPending = useCallback((graph) => {
    if (!graph) return graph;
    let nodes = graph.document.nodes;
    for (const [key, p] of pending.current) {
      if (p.kind !== 'graph') continue;
      if (p.revision !== null && graph.revision >= p.revision) {
        pending.current.delete(key);
      } else if (nodes[p.node]) {
        const n = nodes[p.node];
        nodes = { ...nodes, [p.node]: { ...n, params: { ...n.params, [p.param]: p.value } } };
      }
    }
    return nodes === graph.document.nodes ? graph : { ...graph, document: { ...graph.document, nodes } };
  }, []);
  const withPendingParams = useCallback((s) => {
    let params = s.params;
    for (const [key, p] of pending.current) {
      if (p.kind !== 'params') continue;
      if (p.revision !== null && s.params_revision >= p.revision) {
        pending.current.delete(key);
      } else if (params?.[p.node]) {
        params = { ...params, [p.node]: { ...params[p.node], [p.param]: p.value } };
      }
    }
    return params === s.params ? s : { ...s, params };
  }, []);
  const newest = useCallback((shown, next) => withPending(keepNewest(shown, next)), [withPending]);
  const refresh = useCallback(() => api('/api/state').then((s) => {
    setState((old) => ({ ...withPendingParams(s), graph: s.graph && newest(old?.graph, { ...s.graph, types: undefined }) }));
    setLight(s.light);
    if (s.graph?.types) setTypes(s.graph.types);
  }), [newest, withPendingParams]);
  // A served graph: after an edit, the next frame (or, when the new state fails, a moment) brings the
  // evaluation's node reports and errors.
  const stale = useRef(false);
  const markStale = useCallback(() => {
    stale.current = true;
    setTimeout(() => { if (stale.current) { stale.current = false; refresh().catch(() => {}); } }, 600);
  }, [refresh]);
  useEffect(() => {
    if (stale.current) {
      stale.current = false;
      refresh().catch(() => {});
    }
  }, [frame.n, refresh]);
  const onEdit = useCallback((op) => api('/api/graph', op).then((r) => {
    setState((s) => ({ ...s, graph: newest(s.graph, { ...r.graph, types: undefined }) }));
    setError('');
    markStale();
  }).catch((e) => setError(e.message)), [markStale, newest]);
  useEffect(() => {
    refresh().catch((e) => setError(e.message));
    const onErr = (e) => setError(e.detail);
    window.addEventListener('studio-error', onErr);
    return () => window.removeEventListener('studio-error', onErr);
  }, [refresh]);

  const sendLight = useMemo(() => latestOnly((l) => api('/api/light', l)), []);
  // A graph parameter's value is pending (withPending) from its move until the server has answered with it.
  const sendParam = useMemo(() => latestOnly((p) => {
    const settle = (revision) => {
      const entry = pending.current.get(paramKey(p));
      if (entry && entry.value === p.value) {
        if (revision === null) pending.current.delete(paramKey(p));
        else entry.revision = revision;
      }
    };
    return api('/api/param', p).then((r) => {
      settle(r.revision ?? 0);
      setError('');
    }, (e) => {
      settle(null);  // refused: the server's value is the one to show
      throw e;
    });
  }, paramKey), []);
  const moveLight = useCallback((l, draft = false) => {
    setLight(l);
    sendLight({ ...l, draft });
  }, [sendLight]);
  const servingGraph = state?.source?.kind === 'graph';
  const onParam = useCallback((node, param, value) => {
    const kind = servingGraph && node !== 'preview' ? 'graph' : 'params';
    pending.current.set(paramKey({ node, param }), { node, param, value, kind, revision: null });
    setState((s) => {
      if (s.graph && s.graph.document.nodes[node]) {
        const n = s.graph.document.nodes[node];
        const nodes = { ...s.graph.document.nodes, [node]: { ...n, params: { ...n.params, [param]: value } } };
        return { ...s, graph: { ...s.graph, document: { ...s.graph.document, nodes } } };
      }
      return { ...s, params: { ...s.params, [node]: { ...s.params[node], [param]: value } } };
    });
    sendParam({ node, param, value });
    if (node !== 'preview') markStale();
  }, [sendParam, markStale, servingGraph]);
  const onStroke = useCallback((stroke) => api('/api/paint', stroke).then(() => setError('')).catch((e) => setError(e.message)), []);
  const save = () => api('/api/save', {}).then(() => setError('saved')).catch((e) => setError(e.message));
  const objectDrag = useLightDrag(moveLight);
  const dot = lightToDisc(light);

  if (!state) return <div className="loading">{error || 'connecting to matgraph serve…'}</div>;
  return (
    <div className="studio">
      <header>
        <b>matgraph studio</b> <span className="source">{state.source.path}</span>
        <span className="status" data-testid="status">
          {connected ? 'live' : 'offline'} · frame {frame.n}
        </span>
        <button onClick={save} data-testid="save">Save</button>
        {error && <span className="error" data-testid="error">{error}</span>}
        {state.error && <span className="error">{state.error}</span>}
      </header>
      <main>
        <section className="sheet">
          <h3>Design sheet</h3>
          {frame.sheet && <img src={frame.sheet.src} data-testid="sheet" alt="design sheet" />}
        </section>
        <section className="object">
          <h3>Object</h3>
          <div className="object-view" {...objectDrag} data-testid="object-view">
            {frame.object && <img src={frame.object.src} data-testid="object" alt="object preview" draggable={false} />}
            <div className="light-dot" style={{ transform: `translate(${(dot.x + 1) * 192}px, ${(1 - dot.y) * 192}px)` }} />
          </div>
          <HemisphereWidget light={light} onLight={moveLight} />
        </section>
        {!state.graph && <PaintPanel state={state} sheet={frame.sheet} onStroke={onStroke} />}
        {state.graph && (
          <section className="preview-settings">
            <h3>Preview</h3>
            {state.nodes[0].params.map((p) => (
              <ParamField key={p.name} node="preview" decl={p} value={state.params.preview[p.name] ?? p.default}
                          onChange={(v) => onParam('preview', p.name, v)} />
            ))}
          </section>
        )}
      </main>
      {state.graph ? (
        <GraphEditor graph={state.graph} types={types} onEdit={onEdit} onParam={onParam} />
      ) : (
        <NodeGraph state={state} onParam={onParam} />
      )}
    </div>
  );
}
