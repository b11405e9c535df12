// Runs an exported model in ONNX Runtime (npm onnxruntime-node) on a raw float32 input and compares
// or times it:
//   node ort_run.js MODEL.onnx INPUT.f32 N,C,H,W compare EXPECTED_PREFIX [TOL]
//       reads EXPECTED_PREFIX{pos,cos,sin,width}.f32, prints {"max_abs_diff": {...}}, exits 1 above TOL (1e-4)
//   node ort_run.js MODEL.onnx INPUT.f32 N,C,H,W time WARMUP REPEATS THREADS
//       prints {"median_ms": M, "min_ms": A, "max_ms": B, "ort_version": V}
// The package is found through NODE_PATH (scripts/setup.sh installs it into build/npm/node_modules); the
// build copies this file beside the grasp binary for `grasp bench --onnx`.
'use strict';
const fs = require('fs');
const ort = require('onnxruntime-node');

function readF32(path) {
  const b = fs.readFileSync(path);
  return new Float32Array(b.buffer, b.byteOffset, b.byteLength / 4);
}

async function main() {
  const [model, inputPath, dimsText, mode, ...rest] = process.argv.slice(2);
  if (!model || !inputPath || !dimsText || !mode) throw new Error('usage: ort_run.js MODEL INPUT N,C,H,W compare|time ...');
  const dims = dimsText.split(',').map(Number);
  const threads = mode === 'time' ? Number(rest[2] || 2) : 2;
  const session = await ort.InferenceSession.create(model, {intraOpNumThreads: threads, interOpNumThreads: 1,
                                                            executionProviders: ['cpu']});
  const x = new ort.Tensor('float32', readF32(inputPath), dims);
  if (mode === 'compare') {
    const out = await session.run({x});
    const tol = Number(rest[1] || 1e-4);
    const diffs = {};
    let ok = true;
    for (const name of ['pos', 'cos', 'sin', 'width']) {
      const want = readF32(rest[0] + name + '.f32');
      const got = out[name].data;
      if (got.length !== want.length) throw new Error(`${name}: ${got.length} values, expected ${want.length}`);
      let m = 0;
      for (let i = 0; i < got.length; ++i) m = Math.max(m, Math.abs(got[i] - want[i]) || (Number.isNaN(got[i]) ? Infinity : 0));
      diffs[name] = m;
      ok = ok && m <= tol;
    }
    console.log(JSON.stringify({max_abs_diff: diffs, tolerance: tol}));
    process.exit(ok ? 0 : 1);
  } else if (mode === 'time') {
    const warmup = Number(rest[0] || 1), repeats = Number(rest[1] || 5);
    for (let i = 0; i < warmup; ++i) await session.run({x});
    const ms = [];
    for (let i = 0; i < repeats; ++i) {
      const t0 = process.hrtime.bigint();
      await session.run({x});
      ms.push(Number(process.hrtime.bigint() - t0) / 1e6);
    }
    ms.sort((a, b) => a - b);
    const version = require('onnxruntime-node/package.json').version;
    console.log(JSON.stringify({median_ms: ms[Math.floor(ms.length / 2)], min_ms: ms[0], max_ms: ms[ms.length - 1],
                                ort_version: version}));
  } else {
    throw new Error(`unknown mode '${mode}'`);
  }
}

main().catch((e) => {
  console.error(`ort_run: ${e.message}`);
  process.exit(2);
});
