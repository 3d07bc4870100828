# Asymmetric PPO (sb3_a2d.AsymmetricPPO, the paper's RL (Asym)) on the gridworlds:
# `python -m sb3_a2d.train --algo asym_ppo --env <id>`.
#
# The actor reads the deployable `image`, the value function the privileged `state`; the env is asked for those
# two keys. Each part has its own features extractor (the small CNN for the image, flattening for the state).
# The settings are ppo.yml's (gamma 0.995, lambda 0.9, 2048 interactions per iteration as 8 envs x 256 steps,
# minibatches of 256, a learning rate decayed linearly from 3e-4), so that RL (Asym) differs from RL (Image) in its
# value function alone; they are not tuned for it (ppo.yml says why they differ from A2D's, and why its Adam is
# fused).

a2d_envs/TigerDoor-v0: &gridworld
  n_timesteps: !!float 2e5
  policy: MultiInputPolicy
  env_kwargs:
    observation_keys: [state, image]
  actor_keys: [image]
  critic_keys: [state]
  n_envs: 8
  n_steps: 256
  batch_size: 256
  learning_rate: lin_3e-4
  gamma: 0.995
  gae_lambda: 0.9
  ent_coef: 0.01
  policy_kwargs: "dict(features_extractor_class='sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor', critic_features_extractor_class='stable_baselines3.common.torch_layers.CombinedExtractor', critic_features_extractor_kwargs={}, optimizer_kwargs=dict(eps=1e-5, fused=True))"

a2d_envs/FrozenLake-v0:
  <<: *gridworld

a2d_envs/TigerDoor1-v0:
  <<: *gridworld

a2d_envs/TigerDoor2-v0:
  <<: *gridworld

a2d_envs/TigerDoor3-v0:
  <<: *gridworld

# The occluded-pedestrian scenario: A2D's rollout shape (8 envs x 128 steps) and 4-px patches for the 48x48 image.
a2d_envs/OccludedPedestrianDiscrete-v0: &driving
  <<: *gridworld
  n_timesteps: !!float 1e5
  n_steps: 128
  policy_kwargs: "dict(features_extractor_class='sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor', features_extractor_kwargs=dict(patch_size=4), critic_features_extractor_class='stable_baselines3.common.torch_layers.CombinedExtractor', critic_features_extractor_kwargs={}, optimizer_kwargs=dict(eps=1e-5, fused=True))"

a2d_envs/OccludedPedestrian-v0:
  <<: *driving

# The external suite: ppo.yml's entries (SB3's PPO defaults, 8 envs x 256 steps), the actor on the trainee's
# `view`, the value function on the privileged `state`, so that RL (Asym) differs from PPO on the view in its
# value function alone.
a2d_envs/MiniGrid-LavaGapS7-View3-v0: &external
  n_timesteps: !!float 1.5e5
  policy: MultiInputPolicy
  env_kwargs:
    observation_keys: [state, view]
  actor_keys: [view]
  critic_keys: [state]
  n_envs: 8
  n_steps: 256

a2d_envs/MiniGrid-LavaCrossingS9N1-View3-v0:
  <<: *external
  n_timesteps: !!float 3e5

a2d_envs/MiniGrid-DoorKey-5x5-View3-v0:
  <<: *external
  n_timesteps: !!float 2e5

# The actor reads the RGB view through the A2D trainee's network (the small CNN, 12-px patches: one cell each).
a2d_envs/MiniGrid-LavaGapS7-RGB-v0:
  <<: *external
  n_timesteps: !!float 2e5
  env_kwargs:
    observation_keys: [state, image]
  actor_keys: [image]
  policy_kwargs: "dict(features_extractor_class='sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor', features_extractor_kwargs=dict(patch_size=12))"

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

# The control suite (MuJoCo): ppo.yml's entries, the actor on the 4-frame `view`, the value function on the
# privileged `state`.
a2d_envs/HopperP-v0: &control
  policy: MultiInputPolicy
  env_kwargs:
    observation_keys: [state, view]
    n_stack: 4
  actor_keys: [view]
  critic_keys: [state]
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

# The popgym suite (POPGym): ppo.yml's entries, the actor on the view, the value function on the hidden `state`.
a2d_envs/PopGym-RepeatPreviousEasy-v0: &popgym
  policy: MultiInputPolicy
  env_kwargs:
    observation_keys: [state, view]
  actor_keys: [view]
  critic_keys: [state]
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
