"""What runs on the car: an exported network file (ONNX, or a TensorRT engine built from it),
its metadata, and the controller that turns the network's prediction into speed and steering
commands with the expert's solve. No training code."""
