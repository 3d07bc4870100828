# GPO with a recurrent learner (sb3_a2d.RecurrentGPO: Guided Policy Optimization, Li, Xie and Lu, ICLR 2026, with an
# sb3-contrib LSTM learner) through rl-zoo: `python -m sb3_a2d.train --algo recurrent_gpo --env <id>`. For POMDPs in
# which what the learner sees now is not all it has seen. The guider is A2D's expert (`expert_keys`), feed-forward on
# the privileged state; the learner its trainee (`trainee_keys`), which is what gets evaluated and deployed.
#
# The envs, budgets (`n_timesteps`), keys, views, networks, LSTM sizes and rollout shapes are those of
# recurrent_a2d.yml's entries, so that the two recurrent methods compare on the same footing, and the per-env
# settings of the comparisons (gamma, gae_lambda, ent_coef, normalize) are kept. GPO's own settings are the
# constructor's defaults, the paper's (GPO-Clip, delta = 0.1, alpha = 2, PPO's clip 0.2), as in gpo.yml. A2D's own
# settings of those entries (the divergence term's weight, the projection's passes over the imitation buffer) are
# left out: GPO has no counterpart of either, since its guider is kept near the learner by its own clip and
# backtracking term, and its learner imitates the guider on the rollout, in the guider's minibatches. The learner's
# LSTM runs over the sequences of those minibatches (`batch_size` consecutive transitions, the constructor's default).
# The LSTM's arguments go in policy_kwargs' trainee_kwargs: the shared policy_kwargs also reach the feed-forward guider.

# Tiger Door Memory: the button shows the doors only while the agent stands on it, and the learner must remember
# what it saw for the 4 moves back to the junction. The guider reads the privileged `state` alone (a one-hot of
# everything the views show), the learner the `compact` view, through a 64-unit LSTM, as recurrent_a2d.yml's entry.
a2d_envs/TigerDoorMemory-v0:
  n_timesteps: !!float 3e5
  policy: MultiInputLstmPolicy
  expert_keys: [state]
  trainee_keys: [compact]
  expert_reads_trainee_keys: false
  gamma: 0.995
  gae_lambda: 0.9
  ent_coef: 0.01
  n_envs: 8
  n_steps: 256
  policy_kwargs: "dict(trainee_kwargs=dict(lstm_hidden_size=64))"

# The occluded pedestrian with a glimpse (highway-env; `pip install -e ".[driving]"`), as recurrent_a2d.yml's entry:
# the learner reads the 48x48 `image` through the small CNN (4-px patches) into its LSTM.
a2d_envs/OccludedPedestrianGlimpseDiscrete-v0:
  n_timesteps: !!float 2e5
  policy: MultiInputLstmPolicy
  expert_keys: [state]
  trainee_keys: [image]
  expert_reads_trainee_keys: false
  gamma: 0.995
  gae_lambda: 0.9
  ent_coef: 0.01
  n_envs: 8
  n_steps: 128
  policy_kwargs: "dict(trainee_kwargs=dict(lstm_hidden_size=64, features_extractor_class='sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor', features_extractor_kwargs=dict(patch_size=4)))"

# MiniGrid's Memory (S7) with a 3x3 view, as recurrent_a2d.yml's entry: the guider reads the learner's view too (the
# constructor's default, as the paper's guider input [s, o] does).
a2d_envs/MiniGrid-MemoryS7-View3-v0:
  n_timesteps: !!float 3e5
  policy: MultiInputLstmPolicy
  env_kwargs:
    observation_keys: [state, view]
  expert_keys: [state]
  trainee_keys: [view]
  n_envs: 8
  n_steps: 256

# The control suite (MuJoCo), as recurrent_a2d.yml's entries: one frame of positions, which the learner's LSTM (of
# sb3-contrib's default size) integrates over time.
a2d_envs/HopperP-v0: &control
  policy: MultiInputLstmPolicy
  env_kwargs:
    observation_keys: [state, view]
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

# The popgym suite (POPGym), as recurrent_a2d.yml's entries, the learner's LSTM at sb3-contrib's default size.
a2d_envs/PopGym-RepeatPreviousEasy-v0: &popgym
  policy: MultiInputLstmPolicy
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
