# GPO (sb3_a2d.GPO: Guided Policy Optimization, Li, Xie and Lu, ICLR 2026) through rl-zoo:
# `python -m sb3_a2d.train --algo gpo --env <id>`. The guider is A2D's expert (`expert_keys`), the learner its
# trainee (`trainee_keys`), which is what gets evaluated and deployed.
#
# The envs, budgets (`n_timesteps`), keys, views, networks and rollout shapes are those of A2D's entries for the
# same envs (a2d_trpo.yml for the gridworlds, a2d.yml for the others), so that the two compare on the same footing.
# GPO's own settings are the constructor's defaults, the paper's: GPO-Clip with the inner clip delta = 0.1 and the
# learner's RL weight alpha = 2 (GPO-Penalty: the KL target d = 0.001), PPO's clip 0.2. The per-env settings of the
# comparisons (gamma, gae_lambda, ent_coef), which every method of an env's comparison gets (ppo.yml has them too),
# are kept; A2D's own settings (beta, the divergence term, the imitation buffer) have no counterpart in GPO.

# The paper's gridworlds: the guider reads the privileged `state`, the learner the noisy `image` through the small
# CNN (the compact trainee: -params trainee_keys:"['compact']"; tests/test_gpo.py checks GPO-Clip on it). The state
# holds everything the views show, so the guider does not read them.
a2d_envs/FrozenLake-v0: &gridworld
  n_timesteps: !!float 2e5
  policy: MultiInputPolicy
  expert_keys: [state]
  trainee_keys: [image]
  expert_reads_trainee_keys: false
  gamma: 0.995
  gae_lambda: 0.9
  ent_coef: 0.01
  n_envs: 8
  n_steps: 256
  policy_kwargs: "dict(trainee_kwargs=dict(features_extractor_class='sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor'))"

a2d_envs/TigerDoor-v0:
  <<: *gridworld
  n_timesteps: !!float 1.25e5

a2d_envs/TigerDoor1-v0:
  <<: *gridworld

a2d_envs/TigerDoor2-v0:
  <<: *gridworld

a2d_envs/TigerDoor3-v0:
  <<: *gridworld

# The occluded-pedestrian scenario (highway-env; `pip install -e ".[driving]"`), as in a2d.yml.
a2d_envs/OccludedPedestrianDiscrete-v0: &driving
  n_timesteps: !!float 1e5
  policy: MultiInputPolicy
  expert_keys: [state]
  trainee_keys: [image]
  expert_reads_trainee_keys: false
  gamma: 0.995
  gae_lambda: 0.9
  ent_coef: 0.01
  n_envs: 8
  n_steps: 128
  policy_kwargs: "dict(trainee_kwargs=dict(features_extractor_class='sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor', features_extractor_kwargs=dict(patch_size=4)))"

a2d_envs/OccludedPedestrian-v0:
  <<: *driving

# The external suite (MiniGrid needs the `external` extra), as in a2d.yml: the guider reads the privileged `state`
# and, as the paper's guider input [s, o] does, the learner's `view` too (the constructor's default).
a2d_envs/MiniGrid-LavaGapS7-View3-v0: &external
  n_timesteps: !!float 1.5e5
  policy: MultiInputPolicy
  env_kwargs:
    observation_keys: [state, view]
  expert_keys: [state]
  trainee_keys: [view]
  n_envs: 8
  n_steps: 256

a2d_envs/MiniGrid-LavaCrossingS9N1-View3-v0:
  <<: *external
  n_timesteps: !!float 3e5

a2d_envs/MiniGrid-DoorKey-5x5-View3-v0:
  <<: *external
  n_timesteps: !!float 2e5

a2d_envs/MiniGrid-LavaGapS7-RGB-v0:
  <<: *external
  n_timesteps: !!float 2e5
  env_kwargs:
    observation_keys: [state, image]
  trainee_keys: [image]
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

# Tiger Door Memory with a feed-forward learner, as a2d.yml's entry (recurrent_gpo.yml has the LSTM learner's).
a2d_envs/TigerDoorMemory-v0:
  n_timesteps: !!float 3e5
  policy: MultiInputPolicy
  expert_keys: [state]
  trainee_keys: [compact]
  expert_reads_trainee_keys: false
  gamma: 0.995
  gae_lambda: 0.9
  ent_coef: 0.01
  n_envs: 8
  n_steps: 256

# The glimpse scenario with a feed-forward learner, as a2d.yml's entry.
a2d_envs/OccludedPedestrianGlimpseDiscrete-v0:
  <<: *driving
  n_timesteps: !!float 2e5

# The control suite (MuJoCo), as a2d.yml's entries: the guider reads the `state` and the learner's 4-frame `view`
# (the constructor's default), the learner the view.
a2d_envs/HopperP-v0: &control
  policy: MultiInputPolicy
  env_kwargs:
    observation_keys: [state, view]
    n_stack: 4
  expert_keys: [state]
  trainee_keys: [view]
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

# The popgym suite (POPGym), as a2d.yml's entries: a feed-forward learner on one observation.
a2d_envs/PopGym-RepeatPreviousEasy-v0: &popgym
  policy: MultiInputPolicy
  env_kwargs:
    observation_keys: [state, view]
  expert_keys: [state]
  trainee_keys: [view]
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
