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
    // Wide ranges (0..1000, or value.float's ±1e9) get a slider over a useful span: ten times the larger
    // of the default and the value, within the range; the number field still takes the whole range.
    const span = Math.max(Math.abs(decl.default), Math.abs(Number(value) || 0)) * 10 || 1;
    const lo = decl.min < 0 ? Math.max(decl.min, -span) : decl.min;
    const hi = Math.min(decl.max, Math.max(lo + 1e-6, decl.max - decl.min > 1e6 ? span : Math.abs(decl.default) * 10 || decl.max));
    const step = decl.type === 'int' ? 1 : (hi - lo) / 500;
    const parse = (s) => (decl.type === 'int' ? parseInt(s, 10) : parseFloat(s));
    control = (
      <span className="ranged">
        <input id={id} data-testid={id} type="range" min={lo} max={hi} step={step} value={value}
               onChange={(e) => onChange(parse(e.target.value))} />
        <input type="number" min={decl.min} max={decl.max} step={step} value={Number(Number(value).toPrecision(4))}
               onChange={(e) => Number.isFinite(parse(e.target.value)) && onChange(parse(e.target.value))} />
      </span>
    );
  } else if (decl.type === 'string' || decl.type === 'path') {
    // Text is sent when finished (Enter or leaving the field), not per key: a half-typed file name is no edit.
    const commit = (e) => e.target.value !== value && onChange(e.target.value);
    control = <input key={String(value)} id={id} data-testid={id} type="text" defaultValue={value}
                     onBlur={commit} onKeyDown={(e) => e.key === 'Enter' && commit(e)} />;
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
