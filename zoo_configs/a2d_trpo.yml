# A2D with the TRPO expert update (sb3_a2d.A2DTRPO) through rl-zoo:
# `python -m sb3_a2d.train --algo a2d_trpo --env <id>`. The arguments of the step have sb3-contrib TRPO's names
# (`target_kl` is the trust region, `n_critic_updates` the value functions' epochs), so rl-zoo's TRPO
# hyperparameters carry over.
#
# Each entry holds only what is specific to its env; every other argument is the constructor's default, which is
# chosen for the algorithm, not for an env. `beta` stays out of the entries because `-i` (resume) passes the
# entry's values over the saved model's. 2048 interactions per iteration as 8 envs x 256 steps, which batches the
# rollout's network calls.
#
# The paper's gridworlds: the env returns all three views (state, compact, image); the expert reads the
# privileged `state`, the trainee the deployable noisy `image` through the small CNN, whose patches are the
# gridworlds' 6-px cells. Variants from the command line, e.g. the compact trainee:
# -params trainee_keys:"['compact']"
# - expert_reads_trainee_keys: false: the state is a one-hot of everything the views show, so reading the image
#   would only cost the expert a CNN.
# - gamma 0.995, gae_lambda 0.9 and ent_coef 0.01, the paper's values for these envs (as in ppo.yml): episodes
#   of up to 100 steps whose only rewards come at the end, and a lambda below 1 that lessens the bias of the
#   asymmetric gradient (the paper's appendix).
# - The TRPO update is the paper's for the gridworlds: under the PPO update (a2d.yml's algorithm) the expert
#   learns to exploit Frozen Lake's hidden ice and the trainee's average of it walks onto the ice, also with the
#   PPO epochs stopped early at TRPO's KL and with a stronger divergence term (the A2D results page shows the runs).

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

# The README's job: the budget after which the image trainee has reached the optimum on every seed of the
# gridworld results page, with a few iterations to spare (fewer leave some seeds short of it at the end)
a2d_envs/TigerDoor-v0:
  <<: *gridworld
  n_timesteps: !!float 1.25e5

a2d_envs/TigerDoor1-v0:
  <<: *gridworld

a2d_envs/TigerDoor2-v0:
  <<: *gridworld

a2d_envs/TigerDoor3-v0:
  <<: *gridworld
