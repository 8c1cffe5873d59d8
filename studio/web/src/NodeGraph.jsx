import React, { useMemo } from 'react';
import { ReactFlow, Background, Controls, Handle, Position } from '@xyflow/react';
import '@xyflow/react/dist/style.css';
import ParamField from './ParamField.jsx';

// A node card: its type, doc and one control per declared parameter.
function ParamNode({ data }) {
  const { decl, values, onParam } = data;
  return (
    <div className="node-card">
      <Handle type="target" position={Position.Left} />
      <div className="node-title" title={decl.doc}>{data.label}</div>
      <div className="node-doc">{decl.doc}</div>
      {decl.params.map((p) => (
        <ParamField key={p.name} node={data.label} decl={p}
                    value={values[p.name] ?? p.default} onChange={(v) => onParam(data.label, p.name, v)} />
      ))}
      <Handle type="source" position={Position.Right} />
    </div>
  );
}

const nodeTypes = { param: ParamNode };

// The studio's nodes for a material folder: the folder's scalars feed the preview.
function NodeGraph({ state, onParam }) {
  const nodes = useMemo(
    () =>
      state.nodes.map((decl, i) => ({
        id: decl.type,
        type: 'param',
        position: { x: 20 + i * 330, y: 20 },
        data: { label: decl.type, decl, values: state.params[decl.type] || {}, onParam },
      })),
    [state.nodes, state.params, onParam],
  );
  const edges = useMemo(
    () => (nodes.length > 1 ? [{ id: 'm-p', source: nodes[0].id, target: nodes[1].id, animated: true }] : []),
    [nodes],
  );
  return (
    <div className="graph" data-testid="graph">
      <ReactFlow nodes={nodes} edges={edges} nodeTypes={nodeTypes} fitView proOptions={{ hideAttribution: true }}
                 nodesConnectable={false} minZoom={0.3}>
        <Background />
        <Controls showInteractive={false} />
      </ReactFlow>
    </div>
  );
}

// Memoised: a light drag re-renders the page at pointer rate, and this panel's props do not change then.
export default React.memo(NodeGraph);
