"""gymnasium environments of the simulator; importing this package registers them:

    import gymnasium as gym
    import neural_rmp.gym
    env = gym.make("neural_rmp/Navigate-v0", map="home_01", vehicle="minirccar")
    envs = gym.make_vec("neural_rmp/Navigate-v0", num_envs=8,
                        vectorization_mode="vector_entry_point")   # one world, 8 cars

See :mod:`neural_rmp.gym.env` (arguments, observation, action, end rules),
:mod:`neural_rmp.gym.parts` (the simulator from plain arguments),
:mod:`neural_rmp.gym.rewards` (the reward's named terms) and
:mod:`neural_rmp.gym.vector` (the batched form).
"""

from gymnasium.envs.registration import register, registry

ENV_ID = "neural_rmp/Navigate-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="neural_rmp.gym.env:NavigateEnv",
             vector_entry_point="neural_rmp.gym.vector:NavigateVectorEnv")
