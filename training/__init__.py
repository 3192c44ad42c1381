"""urgr's training code as one package, run from the repository's root with `python3 -m`:
training.train_hand, training.evaluate, training.export_onnx, ... (the trainers and exporters),
training.urgr_train (their library), training.synth (the synthetic renderer) and training.tools."""
