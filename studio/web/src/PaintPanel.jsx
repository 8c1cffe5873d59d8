import React, { useEffect, useRef, useState } from 'react';

// The brush on a specular map's disc. The disc (with the red dots: where each viewport's half vector lands)
// is cut out of the current sheet frame, so the artist paints where a highlight will show. Positions are
// sent as fractions of the map; the server paints the map and saves it (temporary file + rename).
function PaintPanel({ state, sheet, onStroke }) {
  const canvas = useRef(null);
  const overlay = useRef(null);
  const [map, setMap] = useState(0);
  const [color, setColor] = useState('#ffffff');
  const [radius, setRadius] = useState(0.04);
  const [opacity, setOpacity] = useState(1);
  const [erase, setErase] = useState(false);
  const stroke = useRef(null);
  const disc = state.sheet.discs[map];
  const size = 340;

  useEffect(() => {
    const c = canvas.current;
    if (!c || !sheet || !disc) return;
    const g = c.getContext('2d');
    g.imageSmoothingEnabled = true;
    g.drawImage(sheet, disc.x, disc.y, disc.size, disc.size, 0, 0, size, size);
  }, [sheet, disc]);

  if (!disc) return <div className="panel">No specular map to paint.</div>;

  const at = (ev) => {
    const r = ev.currentTarget.getBoundingClientRect();
    return [(ev.clientX - r.left) / r.width, (ev.clientY - r.top) / r.height];
  };
  const draw = (pts) => {
    const g = overlay.current.getContext('2d');
    g.clearRect(0, 0, size, size);
    g.strokeStyle = erase ? '#000' : color;
    g.globalAlpha = opacity;
    g.lineWidth = radius * 2 * size;
    g.lineCap = g.lineJoin = 'round';
    g.beginPath();
    pts.forEach(([x, y], i) => (i ? g.lineTo(x * size, y * size) : g.moveTo(x * size, y * size)));
    if (pts.length === 1) g.lineTo(pts[0][0] * size + 0.01, pts[0][1] * size);
    g.stroke();
  };
  const handlers = {
    onPointerDown: (ev) => {
      ev.currentTarget.setPointerCapture(ev.pointerId);
      stroke.current = [at(ev)];
      draw(stroke.current);
    },
    onPointerMove: (ev) => {
      if (!stroke.current) return;
      stroke.current.push(at(ev));
      draw(stroke.current);
    },
    onPointerUp: async () => {
      const pts = stroke.current;
      stroke.current = null;
      if (!pts) return;
      await onStroke({ map, points: pts, color, radius, opacity, erase });
      overlay.current.getContext('2d').clearRect(0, 0, size, size);
    },
  };
  return (
    <div className="panel paint">
      <h3>Brush</h3>
      <div className="disc" style={{ width: size, height: size }}>
        <canvas ref={canvas} width={size} height={size} />
        <canvas ref={overlay} width={size} height={size} data-testid="paint-disc" className="overlay" {...handlers} />
      </div>
      <div className="tools">
        <label>map <select value={map} onChange={(e) => setMap(+e.target.value)}>
          {state.sheet.discs.map((_, k) => <option key={k} value={k}>specular_{k}</option>)}
        </select></label>
        <label>colour <input type="color" data-testid="brush-color" value={color} onChange={(e) => setColor(e.target.value)} /></label>
        <label>radius <input type="range" min="0.005" max="0.25" step="0.005" value={radius} onChange={(e) => setRadius(+e.target.value)} /></label>
        <label>opacity <input type="range" min="0" max="1" step="0.05" value={opacity} onChange={(e) => setOpacity(+e.target.value)} /></label>
        <label><input type="checkbox" checked={erase} onChange={(e) => setErase(e.target.checked)} /> eraser</label>
      </div>
    </div>
  );
}

// Memoised: a light drag re-renders the page at pointer rate, and this panel's props do not change then.
export default React.memo(PaintPanel);
