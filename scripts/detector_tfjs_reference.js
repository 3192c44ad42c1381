// Runs the original TF.js NanoDet graph (pure-JS CPU backend of @tensorflow/tfjs) on a raw float32
// input, so that scripts/detector_validate_tfjs.py can compare the converted ONNX against it.
// Usage: NODE_PATH=<dir with @tensorflow/tfjs> node detector_tfjs_reference.js MODEL_DIR INPUT.f32 OUT_DIR
// (MODEL_DIR holds nanodet.json + nanodet.bin; OUT_DIR receives <output name>.f32 per output).
const fs = require('fs');
const path = require('path');
const tf = require('@tensorflow/tfjs');

async function main() {
  const [modelDir, inputPath, outDir] = process.argv.slice(2);
  const model = JSON.parse(fs.readFileSync(path.join(modelDir, 'nanodet.json')));
  const bin = fs.readFileSync(path.join(modelDir, 'nanodet.bin'));
  const weightSpecs = model.weightsManifest.flatMap((group) => group.weights);
  const weightData = bin.buffer.slice(bin.byteOffset, bin.byteOffset + bin.byteLength);
  await tf.setBackend('cpu');
  const graph = await tf.loadGraphModel(tf.io.fromMemory({
    modelTopology: model.modelTopology, weightSpecs, weightData, format: model.format,
    generatedBy: model.generatedBy, convertedBy: model.convertedBy, signature: model.signature,
  }));
  const raw = fs.readFileSync(inputPath);
  const input = tf.tensor(new Float32Array(raw.buffer, raw.byteOffset, raw.byteLength / 4), [1, 3, 416, 416]);
  const names = Object.keys(model.signature.outputs);
  const outputs = graph.execute(input, names);
  for (let i = 0; i < names.length; i += 1) {
    const data = outputs[i].dataSync();
    fs.writeFileSync(path.join(outDir, `${names[i].split(':')[0]}.f32`), Buffer.from(data.buffer));
    console.log(names[i], outputs[i].shape.join('x'));
  }
}
main().catch((e) => { console.error(e); process.exit(1); });
