# A2D (sb3_a2d.A2D) on the paper's gridworlds: `python -m sb3_a2d.train --algo a2d --env <id>`.
#
# The env returns all three views (state, compact, image); the expert reads the privileged `state`, the trainee
# the deployable noisy `image` through a small CNN. Other A2D arguments keep their defaults (beta 1.0 decaying
# x0.8 per iteration, gae_lambda 0.9, ent_coef 0.01, imitation buffer of 5000); 2048 steps per iteration as 8 envs x 256 steps, which batches the rollout's network calls (about 2x faster on a CPU than 1 env x 2048).
# Variants from the command line, e.g. the compact trainee: -params trainee_keys:"['compact']"
#
# Measured (development machine, 200k steps, 3 seeds, compact trainee, see the README): expert_update: trpo
# solves Tiger Door on 3 of 3 seeds (trainee 1.86-1.99, optimum 2); Frozen Lake is not reliably solved yet
# (-8.8 / -0.1 / 3.6, optimum 4). Tiger Door 1-3 are not measured yet; Tiger Door 1 uses the trainee's Q
# function, which the paper finds necessary there.

a2d_envs/TigerDoor-v0: &gridworld
  n_timesteps: !!float 2e5
  policy: MultiInputPolicy
  n_envs: 8
  n_steps: 256
  expert_keys: [state]
  trainee_keys: [image]
  expert_update: trpo
  policy_kwargs: "dict(trainee_kwargs=dict(features_extractor_class='sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor'))"

a2d_envs/FrozenLake-v0:
  <<: *gridworld

a2d_envs/TigerDoor1-v0:
  <<: *gridworld
  use_q: true

a2d_envs/TigerDoor2-v0:
  <<: *gridworld

a2d_envs/TigerDoor3-v0:
  <<: *gridworld
