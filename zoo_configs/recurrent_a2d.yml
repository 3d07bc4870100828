# A2D with a recurrent trainee (sb3_a2d.RecurrentA2D: the PPO expert update, an sb3-contrib LSTM trainee) through
# rl-zoo: `python -m sb3_a2d.train --algo recurrent_a2d --env <id>`. For POMDPs in which what the trainee sees now
# is not all it has seen (a2d_envs.MEMORY_IDS).
#
# Each entry holds only what is specific to its env; every other argument is the constructor's default. The
# LSTM's arguments go in policy_kwargs' trainee_kwargs: the shared policy_kwargs also reach the feed-forward expert.

# Tiger Door Memory: the button shows the doors only while the agent stands on it, and the trainee must remember
# what it saw for the 4 moves back to the junction. The expert reads the privileged `state`, the trainee the
# `compact` view. As for the other gridworlds (a2d_trpo.yml): the state is a one-hot of everything the views show,
# so the expert does not read them; gamma 0.995, gae_lambda 0.9 and ent_coef 0.01 are the paper's gridworld
# values (episodes of up to 100 steps whose only rewards come at the end). A 64-unit LSTM holds the one bit of the
# layout and where the agent has been.
# - A fixed divergence weight of 1.0. Without the term (the constructor's default) the expert learns the MDP's
#   route, which never visits the button, and leaves the trainee nothing to remember. Until the trainee
#   remembers, F cannot fall far below what forgetting the button costs it, and the expert must keep showing the
#   layout-dependent choice that the trainee learns to remember from. An adapted weight holds F at
#   target_divergence, below that cost, the expert near what the trainee does now, and the trainee at its
#   memoryless gamble.
# - 300k interactions, 100k more than the other gridworlds: the trainee learns to remember only once the expert
#   has settled on the layout-dependent route, late in training. The memory suite's other methods get the same.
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
  expert_divergence_coef: 1.0
  policy_kwargs: "dict(trainee_kwargs=dict(lstm_hidden_size=64))"

# The occluded pedestrian with a glimpse (highway-env; `pip install -e ".[driving]"`): the child shows itself for a
# moment, hides, then runs out, and a driver that remembers the glimpse can stop in time. The expert reads the
# privileged `state`, the trainee the 48x48 `image` through the small CNN (4-px patches, the child's size) into
# its LSTM; the other settings are the driving entries' (a2d.yml), except for the divergence term.
# - No divergence term (the paper's update, the constructor's default). The driving entries' weight keeps the
#   expert of a feed-forward trainee from what that trainee cannot copy (speeding past the truck when no child is
#   there). A trainee that remembers can tell the two cases apart (no glimpse, no child), and the term only holds
#   the expert at what the trainee does now: an expert that drives like a trainee not yet remembering the glimpse
#   does not brake for the child either, and shows the trainee nothing to remember.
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

# MiniGrid's Memory (S7) with a 3x3 view: the object to match is seen at the start and must be remembered down the
# corridor. As the external suite's entries (a2d.yml): the keys, the rollout shape and the budget; the expert
# reads the trainee's view too (the constructor's default). Each minibatch of the projection holds sequences of
# up to imitation_sequence_length steps, which span the walk from the object to the choice.
# - 8 passes over the imitation buffer per iteration instead of 2: the trainee learns what to keep in its LSTM
#   from the projection alone, and the expert's turn at the corridor's end, the only labels that depend on the
#   object seen at the start, are a few of each pass's steps. AIL (LSTM), which learns only by this projection,
#   gets the same passes.
a2d_envs/MiniGrid-MemoryS7-View3-v0:
  n_timesteps: !!float 3e5
  policy: MultiInputLstmPolicy
  env_kwargs:
    observation_keys: [state, view]
  expert_keys: [state]
  trainee_keys: [view]
  n_envs: 8
  n_steps: 256
  imitation_epochs: 8

# The control suite (MuJoCo), as a2d.yml's entries but for the view: one frame of positions, which the LSTM
# integrates over time. The LSTM's size is sb3-contrib's default.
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

# The popgym suite (POPGym), as a2d.yml's entries, the trainee's LSTM at sb3-contrib's default size.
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
