import React from 'react';

// One parameter's control, generated from its declaration: a slider (+ number) for a ranged number, a
// menu for a choice, a checkbox for a flag, a text field otherwise. The declaration's doc is the tooltip.
export default function ParamField({ node, decl, value, onChange }) {
  const id = `${node}.${decl.name}`;
  const ranged = (decl.type === 'float' || decl.type === 'int') && decl.min !== undefined && decl.max !== undefined;
  let control;
  if (decl.type === 'enum') {
    control = (
      <select id={id} data-testid={id} value={value} onChange={(e) => onChange(e.target.value)}>
        {decl.choices.map((c) => (
          <option key={c}>{c}</option>
        ))}
      </select>
    );
  } else if (decl.type === 'bool') {
    control = <input id={id} data-testid={id} type="checkbox" checked={!!value} onChange={(e) => onChange(e.target.checked)} />;
  } else if (ranged) {
    // Wide ranges (0..1000) get a slider over a useful span: up to ten times the default, within the range.
    const hi = Math.min(decl.max, Math.max(decl.min + 1e-6, Math.abs(decl.default) * 10 || decl.max));
    const step = decl.type === 'int' ? 1 : (hi - decl.min) / 500;
    const parse = (s) => (decl.type === 'int' ? parseInt(s, 10) : parseFloat(s));
    control = (
      <span className="ranged">
        <input id={id} data-testid={id} type="range" min={decl.min} max={hi} step={step} value={value}
               onChange={(e) => onChange(parse(e.target.value))} />
        <input type="number" min={decl.min} max={decl.max} step={step} value={Number(Number(value).toPrecision(4))}
               onChange={(e) => Number.isFinite(parse(e.target.value)) && onChange(parse(e.target.value))} />
      </span>
    );
  } else {
    control = <input id={id} data-testid={id} type="text" value={JSON.stringify(value)}
                     onChange={(e) => { try { onChange(JSON.parse(e.target.value)); } catch { /* typing */ } }} />;
  }
  return (
    <label className="param nodrag" title={decl.doc}>
      <span className="name">{decl.name}</span>
      {control}
      <span className="doc">{decl.doc}</span>
    </label>
  );
}
