import React, { useRef } from 'react';

// Light direction <-> a point on the unit disc seen from the camera (the visible hemisphere):
// x = sin(az) cos(el), y = sin(el); azimuth 0 = from the camera, 90 = from the right, elevation 90 = above.
export function lightToDisc({ azimuth, elevation }) {
  const a = (azimuth * Math.PI) / 180;
  const e = (elevation * Math.PI) / 180;
  return { x: Math.sin(a) * Math.cos(e), y: Math.sin(e), front: Math.cos(a) >= 0 };
}

export function discToLight(x, y) {
  const r2 = x * x + y * y;
  if (r2 > 1) {
    const r = Math.sqrt(r2);
    x /= r;
    y /= r;
  }
  const z = Math.sqrt(Math.max(0, 1 - x * x - y * y));
  const elevation = (Math.asin(Math.max(-1, Math.min(1, y))) * 180) / Math.PI;
  const azimuth = (Math.atan2(x, z) * 180) / Math.PI;
  return { azimuth, elevation };
}

// Drag on an element to move the light: the element's square is the disc. While the pointer is down the
// light is a draft (the server renders the object at half size to keep up); letting go sends it final.
export function useLightDrag(onLight) {
  const dragging = useRef(false);
  const last = useRef(null);
  const at = (ev, draft) => {
    const r = ev.currentTarget.getBoundingClientRect();
    const x = ((ev.clientX - r.left) / r.width) * 2 - 1;
    const y = 1 - ((ev.clientY - r.top) / r.height) * 2;
    last.current = discToLight(x, y);
    onLight(last.current, draft);
  };
  const finish = () => {
    if (dragging.current && last.current) onLight(last.current, false);
    dragging.current = false;
  };
  return {
    onPointerDown: (ev) => {
      dragging.current = true;
      try {
        ev.currentTarget.setPointerCapture(ev.pointerId);
      } catch {
        // synthetic pointers (tests) cannot be captured
      }
      at(ev, true);
    },
    onPointerMove: (ev) => dragging.current && at(ev, true),
    onPointerUp: () => finish(),
    onPointerCancel: () => finish(),
  };
}

export default function HemisphereWidget({ light, onLight }) {
  const p = lightToDisc(light);
  const drag = useLightDrag(onLight);
  return (
    <div className="hemisphere">
      <svg viewBox="-1.1 -1.1 2.2 2.2" data-testid="hemisphere" {...drag}>
        <circle cx="0" cy="0" r="1" className="dome" />
        <circle cx="0" cy="0" r="0.5" className="ring" />
        <line x1="-1" y1="0" x2="1" y2="0" className="ring" />
        <line x1="0" y1="-1" x2="0" y2="1" className="ring" />
        <circle cx={p.x} cy={-p.y} r="0.09" className={p.front ? 'sun' : 'sun behind'} />
      </svg>
      <div className="caption">
        azimuth {light.azimuth.toFixed(0)}°, elevation {light.elevation.toFixed(0)}°
      </div>
    </div>
  );
}
