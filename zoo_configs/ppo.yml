# PPO baselines on the paper's gridworlds: `python -m sb3_a2d.train --algo ppo --env <id>`.
#
# RL (image): PPO on the trainee's deployable view alone. The env is asked for that key only (env_kwargs), since
# SB3's MultiInputPolicy reads every key it is given. Other views from the command line (they replace env_kwargs
# as a whole): --env-kwargs observation_keys:"['state']" is RL (MDP), observation_keys:"['compact']" RL (compact).
# The settings follow A2D's (gamma 0.995, lambda 0.9, 2048 steps per iteration as 8 envs x 256 steps), except
# for minibatches of 256 and a learning rate decayed linearly from 3e-4: with A2D's minibatches of 64 and a constant
# rate, RL (MDP) left the MDP optimum again after reaching it, and AIL and Pre-Enc take their expert from RL (MDP)
# (the gridworld results page shows the runs).
#
# optimizer_kwargs: SB3's Adam (eps 1e-5) with its fused kernel, which is A2D's default Adam
# (sb3_a2d.common.asymmetric.policies.default_adam_kwargs): the methods compared with A2D get the same speed
# treatment; it changes rounding, not the update.
#
# SB3's PPO does not resolve class names given as strings: get_class_by_name (rl-zoo's own helper, available where
# rl-zoo evaluates policy_kwargs strings) imports the features extractor class.

a2d_envs/TigerDoor-v0: &gridworld
  n_timesteps: !!float 2e5
  policy: MultiInputPolicy
  env_kwargs:
    observation_keys: [image]
  n_envs: 8
  n_steps: 256
  batch_size: 256
  learning_rate: lin_3e-4
  gamma: 0.995
  gae_lambda: 0.9
  ent_coef: 0.01
  policy_kwargs: "dict(features_extractor_class=get_class_by_name('sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor'), optimizer_kwargs=dict(eps=1e-5, fused=True))"

a2d_envs/FrozenLake-v0:
  <<: *gridworld

a2d_envs/TigerDoor1-v0:
  <<: *gridworld

a2d_envs/TigerDoor2-v0:
  <<: *gridworld

a2d_envs/TigerDoor3-v0:
  <<: *gridworld

a2d_envs/TigerDoorMemory-v0:
  <<: *gridworld
  n_timesteps: !!float 3e5

# The occluded-pedestrian scenario: RL (image), and RL (MDP) with --env-kwargs observation_keys:"['state']";
# A2D's rollout shape (8 envs x 128 steps), its minibatches of 64 and constant learning rate (the values the
# driving comparison was measured with), and 4-px patches for the 48x48 image.
a2d_envs/OccludedPedestrianDiscrete-v0: &driving
  <<: *gridworld
  n_timesteps: !!float 1e5
  n_steps: 128
  batch_size: 64
  learning_rate: !!float 3e-4
  policy_kwargs: "dict(features_extractor_class=get_class_by_name('sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor'), features_extractor_kwargs=dict(patch_size=4), optimizer_kwargs=dict(eps=1e-5, fused=True))"

a2d_envs/OccludedPedestrian-v0:
  <<: *driving

a2d_envs/OccludedPedestrianGlimpseDiscrete-v0:
  <<: *driving
  n_timesteps: !!float 2e5

# The external suite: SB3's PPO defaults, with A2D's rollout shape (8 envs x 256 steps) so that both gather the
# same interactions per update, on the trainee's `view` alone (PPO on the view; RL (MDP) with
# --env-kwargs observation_keys:"['state']"). The budgets are the suite's, the same as A2D's.
a2d_envs/MiniGrid-LavaGapS7-View3-v0: &external
  n_timesteps: !!float 1.5e5
  policy: MultiInputPolicy
  env_kwargs:
    observation_keys: [view]
  n_envs: 8
  n_steps: 256

a2d_envs/MiniGrid-LavaCrossingS9N1-View3-v0:
  <<: *external
  n_timesteps: !!float 3e5

a2d_envs/MiniGrid-DoorKey-5x5-View3-v0:
  <<: *external
  n_timesteps: !!float 2e5

# The RGB view goes through the network the A2D trainee uses (the small CNN, 12-px patches: one cell each), so
# that PPO on the view and A2D differ in how they learn, not in what reads the image.
a2d_envs/MiniGrid-LavaGapS7-RGB-v0:
  <<: *external
  n_timesteps: !!float 2e5
  env_kwargs:
    observation_keys: [image]
  policy_kwargs: "dict(features_extractor_class=get_class_by_name('sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor'), features_extractor_kwargs=dict(patch_size=12))"

a2d_envs/MiniGrid-MemoryS7-View3-Stack4-v0:
  <<: *external
  n_timesteps: !!float 3e5

a2d_envs/MiniGrid-MemoryS7-View3-v0:
  <<: *external
  n_timesteps: !!float 3e5

a2d_envs/CartPole-HiddenVelocity-v0:
  <<: *external
  n_timesteps: !!float 1e5

a2d_envs/Pendulum-HiddenVelocity-v0:
  <<: *external
  n_timesteps: !!float 2e5

# The control suite (MuJoCo): SB3's PPO defaults with a2d.yml's rollout shape, VecNormalize and budget, on the
# 4-frame `view` alone (PPO on the view) or, with --env-kwargs observation_keys:"['state']", on the clean state
# (RL (MDP), the privileged oracle).
a2d_envs/HopperP-v0: &control
  policy: MultiInputPolicy
  env_kwargs:
    observation_keys: [view]
    n_stack: 4
  n_timesteps: !!float 1e6
  normalize: true
  n_envs: 8
  n_steps: 256

a2d_envs/HopperP-Noise0.1-v0:
  <<: *control

a2d_envs/HalfCheetahP-v0:
  <<: *control

a2d_envs/HalfCheetahP-Noise0.1-v0:
  <<: *control

a2d_envs/AntP-v0:
  <<: *control

a2d_envs/AntP-Noise0.1-v0:
  <<: *control

# The popgym suite (POPGym): SB3's PPO defaults on one observation (PPO on the view), or the hidden state (RL (MDP)).
a2d_envs/PopGym-RepeatPreviousEasy-v0: &popgym
  policy: MultiInputPolicy
  env_kwargs:
    observation_keys: [view]
  n_timesteps: !!float 3e5
  n_envs: 8
  n_steps: 256

a2d_envs/PopGym-CountRecallEasy-v0:
  <<: *popgym

a2d_envs/PopGym-AutoencodeEasy-v0:
  <<: *popgym

a2d_envs/PopGym-ConcentrationEasy-v0:
  <<: *popgym

a2d_envs/PopGym-MineSweeperEasy-v0:
  <<: *popgym

a2d_envs/PopGym-BattleshipEasy-v0:
  <<: *popgym

a2d_envs/PopGym-PositionOnlyCartPoleEasy-v0:
  <<: *popgym

a2d_envs/PopGym-NoisyPositionOnlyPendulumEasy-v0:
  <<: *popgym
