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
    """A serialized TensorRT engine (TensorRT >= 8.5 name-based I/O; needs the GPU it was built
    on). Device buffers through NVIDIA's cuda-python (``pip install cuda-python``; no torch),
    else through torch's CUDA tensors where torch is installed."""

    def __init__(self, path: Path) -> None:
        try:
            import tensorrt as trt
        except ImportError:
            raise ExportError(f"{path}: a TensorRT engine needs the tensorrt package") from None
        self.cuda = _cuda_memory(path)
        runtime = trt.Runtime(trt.Logger(trt.Logger.WARNING))
        self.engine = runtime.deserialize_cuda_engine(path.read_bytes())
        if self.engine is None:
            raise ExportError(f"{path}: not a TensorRT engine for this GPU and TensorRT")
        self.context = self.engine.create_execution_context()
        self.names = [self.engine.get_tensor_name(i) for i in range(self.engine.num_io_tensors)]

    def __call__(self, batch: dict[str, np.ndarray]) -> np.ndarray:
        inputs = {}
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
            inputs[name] = np.ascontiguousarray(value)
            self.context.set_input_shape(name, inputs[name].shape)
        shape = tuple(self.context.get_tensor_shape("prediction"))
        out = np.empty(shape, dtype=np.float32)
        return self.cuda.run(self.context, inputs, "prediction", out)


def _cuda_memory(path: Path):
    """The device-memory helper: cuda-python's runtime API, else torch."""
    try:
        try:
            from cuda.bindings import runtime as cudart  # cuda-python >= 12.6
        except ImportError:
            from cuda import cudart  # older cuda-python
        return _CudartMemory(cudart)
    except ImportError:
        pass
    try:
        import torch
    except ImportError:
        raise ExportError(f"{path}: a TensorRT engine needs cuda-python (pip install "
                          "cuda-python) or torch with CUDA for its device buffers") from None
    return _TorchMemory(torch)


class _CudartMemory:
    """Copies in, runs the engine and copies out with the CUDA runtime API (cuda-python)."""

    def __init__(self, cudart) -> None:
        self.cudart = cudart
        self.stream = self._check(cudart.cudaStreamCreate())

    def _check(self, result):
        err, *value = result if isinstance(result, tuple) else (result,)
        if int(err) != 0:
            raise RuntimeError(f"CUDA error {err}")
        return value[0] if value else None

    def run(self, context, inputs: dict[str, np.ndarray], output: str, out: np.ndarray
            ) -> np.ndarray:
        rt = self.cudart
        to_device = rt.cudaMemcpyKind.cudaMemcpyHostToDevice
        pointers = {}
        try:
            for name, host in {**inputs, output: out}.items():
                pointers[name] = self._check(rt.cudaMalloc(max(host.nbytes, 1)))
                context.set_tensor_address(name, int(pointers[name]))
            for name, host in inputs.items():
                self._check(rt.cudaMemcpyAsync(pointers[name], host.ctypes.data, host.nbytes,
                                               to_device, self.stream))
            context.execute_async_v3(int(self.stream))
            self._check(rt.cudaMemcpyAsync(out.ctypes.data, pointers[output], out.nbytes,
                                           rt.cudaMemcpyKind.cudaMemcpyDeviceToHost,
                                           self.stream))
            self._check(rt.cudaStreamSynchronize(self.stream))
        finally:
            for pointer in pointers.values():
                rt.cudaFree(pointer)
        return out


class _TorchMemory:
    """The same through torch's CUDA tensors."""

    def __init__(self, torch) -> None:
        self.torch = torch

    def run(self, context, inputs: dict[str, np.ndarray], output: str, out: np.ndarray
            ) -> np.ndarray:
        torch = self.torch
        tensors = {name: torch.from_numpy(host).cuda() for name, host in inputs.items()}
        tensors[output] = torch.empty(out.shape, dtype=torch.float32, device="cuda")
        for name, t in tensors.items():
            context.set_tensor_address(name, t.data_ptr())
        stream = torch.cuda.current_stream()
        context.execute_async_v3(stream.cuda_stream)
        stream.synchronize()
        out[...] = tensors[output].cpu().numpy()
        return out
