"""Deployment: ONNX export, TensorRT engines and the runtime controller (issue 7)."""
