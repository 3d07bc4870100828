# A2D (sb3_a2d.A2D, the PPO expert update) through rl-zoo: `python -m sb3_a2d.train --algo a2d --env <id>`.
# The paper's gridworlds use the TRPO expert update: their entries are in a2d_trpo.yml (`--algo a2d_trpo`).
#
# Each entry holds only what is specific to its env; every other argument is the constructor's default, which is
# chosen for the algorithm, not for an env. `beta` stays out of the entries because `-i` (resume) passes the
# entry's values over the saved model's. 8 envs x `n_steps` batch the rollout's network calls.

# The occluded-pedestrian scenario (highway-env; `pip install -e ".[driving]"`): the expert reads the privileged
# `state` (the child's position included), the trainee the 48x48 occluded `image`, in which the child is a 4x4-px
# square once in sight: 4-px patches for the small CNN. 1024 interactions per iteration as 8 envs x 128 steps
# (episodes last at most 90 steps). The state holds everything the image shows, so the expert does not read it.
# gamma 0.995, gae_lambda 0.9 and ent_coef 0.01 as the driving comparison's PPO entries (ppo.yml) have them.
# expert_divergence_coef 1.0, fixed (the constructor adapts it): an expert that knows whether a child is
# there could otherwise learn to speed past the truck when there is none, which the trainee cannot copy; the term
# keeps the expert where the trainee can follow.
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
  expert_divergence_coef: 1.0
  policy_kwargs: "dict(trainee_kwargs=dict(features_extractor_class='sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor', features_extractor_kwargs=dict(patch_size=4)))"

a2d_envs/OccludedPedestrian-v0:
  <<: *driving

# The external suite (MiniGrid and classic control through a2d_envs' wrappers; MiniGrid needs the `external`
# extra): only what is specific to each env, so that A2D's own settings are the constructor's defaults (they are
# chosen for the algorithm, not per env). The expert reads the privileged `state`, the trainee the deployable
# `view` (a symbolic egocentric view, or positions stacked over frames); the rollout shape of the gridworld
# entries (8 envs x 256 steps); the budgets are those of the suite, the same for every method of an env.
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

# The same task as LavaGapS7-View3 seen in pixels: the trainee (and the expert, which reads the trainee's keys too)
# reads the RGB `image` through the small CNN, whose patches are the 12-px cells a2d_envs draws (one cell each).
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

# Tiger Door Memory with a feed-forward trainee: the baseline of recurrent_a2d.yml's entry, with the same settings
# (see there); with `frame_stack: 4` the trainee sees the last 4 views, one fewer than the memory the task needs.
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

# The glimpse scenario with a feed-forward trainee: the baseline of recurrent_a2d.yml's entry (the driving
# entries' settings above).
a2d_envs/OccludedPedestrianGlimpseDiscrete-v0:
  <<: *driving
  n_timesteps: !!float 2e5

# The control suite (MuJoCo; `pip install -e ".[mujoco]"`): the expert reads the privileged `state` (the task's
# clean observation, velocities included) and, as the constructor's default has it, the trainee's view; the trainee the `view` (joint positions, noisy on the Noise ids) over
# its last 4 frames, from which a feed-forward policy can estimate velocities. VecNormalize and 8 envs x 256
# steps, as locomotion is usually run; the budget is the suite's, the same for every method of an env. The suite's
# AIL is these entries with train_expert=False and the RL (MDP) expert, whose `state` the runner scales with the
# VecNormalize statistics that expert was trained under, and leaves out of AIL's own VecNormalize.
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

# The popgym suite (POPGym; `pip install -e ".[popgym]"`): the expert reads the task's hidden `state`, the
# trainee its `view` (one observation: a feed-forward trainee has no memory, recurrent_a2d.yml's has).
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
