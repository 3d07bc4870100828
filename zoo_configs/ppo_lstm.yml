# sb3-contrib's RecurrentPPO (rl-zoo's `ppo_lstm`) on the trainee's view alone: the baseline that a recurrent A2D
# trainee must beat, with the same LSTM, discount and rollout shape as recurrent_a2d.yml's entries. Envs that are
# not here take rl-zoo's own hyperparams/ppo_lstm.yml.
# Adam is fused, as recurrent A2D's is by default (ppo.yml says why).

a2d_envs/TigerDoorMemory-v0:
  n_timesteps: !!float 3e5
  policy: MultiInputLstmPolicy
  env_kwargs:
    observation_keys: [compact]
  n_envs: 8
  n_steps: 256
  batch_size: 256
  gamma: 0.995
  gae_lambda: 0.9
  ent_coef: 0.01
  policy_kwargs: "dict(lstm_hidden_size=64, optimizer_kwargs=dict(eps=1e-5, fused=True))"

a2d_envs/OccludedPedestrianGlimpseDiscrete-v0:
  n_timesteps: !!float 2e5
  policy: MultiInputLstmPolicy
  env_kwargs:
    observation_keys: [image]
  n_envs: 8
  n_steps: 128
  batch_size: 64
  gamma: 0.995
  gae_lambda: 0.9
  ent_coef: 0.01
  policy_kwargs: "dict(lstm_hidden_size=64, features_extractor_class=get_class_by_name('sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor'), features_extractor_kwargs=dict(patch_size=4), optimizer_kwargs=dict(eps=1e-5, fused=True))"

a2d_envs/MiniGrid-MemoryS7-View3-v0:
  n_timesteps: !!float 3e5
  policy: MultiInputLstmPolicy
  env_kwargs:
    observation_keys: [view]
  n_envs: 8
  n_steps: 256

# The control suite (MuJoCo): RecurrentPPO's defaults on one frame of the view, with the suite's rollout shape,
# VecNormalize and budget.
a2d_envs/HopperP-v0: &control
  policy: MultiInputLstmPolicy
  env_kwargs:
    observation_keys: [view]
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

# The popgym suite (POPGym): RecurrentPPO's defaults on the view, with the suite's rollout shape and budget.
a2d_envs/PopGym-RepeatPreviousEasy-v0: &popgym
  policy: MultiInputLstmPolicy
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
