# The 240-degree laser (docs/reference.md, "Laser"; neural_rmp.sim.world.sensors.LaserParams).
beams: 50
fov_min: -120.0        # deg
fov_step: 4.8          # deg
max_range: 50.0        # m
height: 0.2            # m above the floor
noise_std: 0.0         # m (reference: noiseless)
dropout: 0.0           # probability a beam returns nothing
backend: analytic      # analytic (compiled 2-D cast) | pybullet (rayTestBatch)
