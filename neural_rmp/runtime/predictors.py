"""Predictors of an exported network: numpy batch in, predictions in label units out."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from neural_rmp.runtime.model_file import ExportError, feeds, onnx_session


class OnnxPredictor:
    """onnxruntime on the CPU: batch of inputs → predictions in label units."""

    def __init__(self, path: Path, threads: int = 1) -> None:
        self.session = onnx_session(path, threads)

    def __call__(self, batch: dict[str, np.ndarray]) -> np.ndarray:
        return self.session.run(["prediction"], feeds(batch, self.session))[0]


class TensorRTPredictor:
    """A serialized TensorRT engine (TensorRT ≥ 10 name-based I/O; needs the GPU it was built
    on). Uses torch CUDA tensors for the buffers."""

    def __init__(self, path: Path) -> None:
        try:
            import tensorrt as trt
            import torch
        except ImportError:
            raise ExportError(f"{path}: a TensorRT engine needs the tensorrt package") from None
        runtime = trt.Runtime(trt.Logger(trt.Logger.WARNING))
        self.engine = runtime.deserialize_cuda_engine(path.read_bytes())
        if self.engine is None:
            raise ExportError(f"{path}: not a TensorRT engine for this GPU and TensorRT")
        self.context = self.engine.create_execution_context()
        self.torch = torch
        self.names = [self.engine.get_tensor_name(i) for i in range(self.engine.num_io_tensors)]

    def __call__(self, batch: dict[str, np.ndarray]) -> np.ndarray:
        torch = self.torch
        tensors = {}
        for name in self.names:
            if name == "prediction":
                continue
            value = batch[name]
            if name == "image":
                value = value.transpose(0, 3, 1, 2) if value.shape[-1] == 3 else value
                kind = str(self.engine.get_tensor_dtype(name)).lower()
                value = value.astype(np.uint8 if "uint8" in kind else np.float32)
            else:
                value = value.astype(np.float32)
            tensors[name] = torch.from_numpy(np.ascontiguousarray(value)).cuda()
            self.context.set_input_shape(name, tuple(tensors[name].shape))
        shape = tuple(self.context.get_tensor_shape("prediction"))
        tensors["prediction"] = torch.empty(shape, dtype=torch.float32, device="cuda")
        for name, t in tensors.items():
            self.context.set_tensor_address(name, t.data_ptr())
        stream = torch.cuda.current_stream()
        self.context.execute_async_v3(stream.cuda_stream)
        stream.synchronize()
        return tensors["prediction"].cpu().numpy()
