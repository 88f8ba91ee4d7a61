"""neural_rmp: Neural Autonomous Navigation with Riemannian Motion Policy, in plain Python.

The package's rooms form one direction of imports: each imports only rooms below it, never one
above (not even inside a function); rooms on one line are independent of each other. The
import-linter contract in ``pyproject.toml`` holds this order, top to bottom:

====================  =========================================================================
``__main__``, ``cli``   the main job and the command-line entry points (Hydra mains)
``pipeline``            the main job's stages: generate → train → evaluate → export
``eval``, ``deploy``    closed-loop evaluation and Table 1 | ONNX/TensorRT export with parity
``training``            ``train()``: Lightning fit, DAgger collection wired into the data module
``models``              the networks, their config-built form, checkpoints, a torch predictor
``data``                HDF5 shards, generation, the dataset with expert labels, logs
``viz``                 pictures and films of runs, RMPs and predictions
``scene``               one door to the simulator: space, planner, episodes, world, rollout
``ros2``                the ROS 2 node: message conversion, its ROS-free core, the rclpy wiring
``runtime``             what runs on the car: exported model files, predictors, the controller
``agents``              observations → commands: the expert agent, learned agents, fail-safe
``rollout``, ``scripted``  the batched closed loop | the analytic scripted scenarios
``sim``, ``heads``      spaces over ``sim.maps`` (grids, generator, ROS and drawn maps),
                        ``sim.world`` (pybullet, sensors) and ``sim.planning`` (planner,
                        episodes) | the heads' registry: label, decode into a command, loss
``rmp``                 the RMP mathematics and the expert (the paper's section III)
``ranges``              the range rule of every numeric config key
``config``, ``io``,      config access and errors, atomic files and figures,
``threads``, ``geometry2d``,  compiled-loop threads and core counts, 2-D geometry and laser end
``camera_views``,       points, the camera views and the image they make side by side, the
``limits``              limits on files from outside (checked on headers before reading)
``compiled``            numba's njit/prange, or plain Python where numba is not installed
====================  =========================================================================

Formulas, parameters and protocol: ``docs/reference.md``.
"""

__version__ = "0.1.0"
