# A2D (sb3_a2d.A2D) on the paper's gridworlds: `python -m sb3_a2d.train --algo a2d --env <id>`.
#
# The env returns all three views (state, compact, image); the expert reads the privileged `state`, the trainee
# the deployable noisy `image` through a small CNN. Other A2D arguments keep their defaults (beta 1.0 decaying
# x0.8 per iteration, gae_lambda 0.9, ent_coef 0.01, imitation buffer of 5000); 2048 interactions per iteration
# as 8 envs x 256 steps, which batches the rollout's network calls; `beta`
# stays out of the entries because `-i` (resume) passes the entry's values over the saved model's.
# Variants from the command line, e.g. the compact trainee: -params trainee_keys:"['compact']"
#
# Measured (development machine, 2 busy cores; README "Training with rl-zoo3" and "Measured so far"):
# - Tiger Door, image trainee, through this file: the stochastic trainee reached the POMDP optimum (2.0) at the
#   75k-interaction evaluation in 3 of 3 runs (n_envs 1 x 2048 steps, 1 run; n_envs 8 x 256 steps, 2 runs) and
#   ended at 2.00 / 1.98 / 1.96 over 100 episodes. 8 envs x 256 steps gather the same 2048 interactions per
#   iteration as 1 x 2048; the rollout is 4x faster, the whole run 1.3x (8-8.5 min for 100k here; 22 min for
#   200k with one env).
# - expert_divergence_coef 1.0 (the divergence F in the expert's loss, not in the paper's update): without it the
#   expert learns to exploit the hidden ice in Frozen Lake and the trainee's average of it walks onto the ice
#   (compact trainee, 200k, 3 seeds: final 3.83 / 2.47 / -10.9, optimum 4; lambda 0.5 and use_q did not help).
#   With it (harness, these entries, 200k, 3 seeds, final stochastic trainee over 2000 episodes): Frozen Lake
#   4.00 / 4.00 / 4.00 (compact) and 4.00 / 3.99 / 4.00 (image); Tiger Door 2.00 / 2.00 / 1.91 (compact) and
#   2.00 / 2.00 / 1.94 (image), first at 1.7 or more after 82k-102k interactions, so the Tiger Door entry's 100k is
#   at the edge (README, "Measured so far"). Tiger Door 1-3, compact trainee, 200k, three seeds each, all at their
#   POMDP optima: Tiger Door 1 16.00 x 3, Tiger Door 2 14.00 x 3, Tiger Door 3 12.00 x 3.
#   Unlike the paper's update, this one needs no Q function on Tiger Door 1: with use_q (the paper's advice) it
#   stayed blind, -44.1, unless gae_lambda 0.5 and ent_coef 0.02 (the paper's Q settings; 16.00 on one seed).
#   The constructor's default coefficient, 5.0 (image trainee, 400k): Frozen Lake 4.00 on 5 of 5 seeds, none
#   leaving the optimum (at 1.0, one of five drifted late to 2.77), but first at 82k-102k against 61k; Tiger Door
#   first at 102k-143k against 82k-102k. 1.0 stays, as the main figure used it (README, "Measured so far").

a2d_envs/FrozenLake-v0: &gridworld
  n_timesteps: !!float 2e5
  policy: MultiInputPolicy
  expert_keys: [state]
  trainee_keys: [image]
  expert_update: trpo
  expert_divergence_coef: 1.0
  n_envs: 8
  n_steps: 256
  policy_kwargs: "dict(trainee_kwargs=dict(features_extractor_class='sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor'))"

a2d_envs/TigerDoor-v0:
  <<: *gridworld
  n_timesteps: !!float 1e5

a2d_envs/TigerDoor1-v0:
  <<: *gridworld

a2d_envs/TigerDoor2-v0:
  <<: *gridworld

a2d_envs/TigerDoor3-v0:
  <<: *gridworld

# The occluded-pedestrian scenario (highway-env; `pip install -e ".[driving]"`): the expert reads the privileged
# `state` (the child's position included), the trainee the 48x48 occluded `image`, in which the child is a 4x4-px
# square once in sight: 4-px patches for the small CNN. 1024 interactions per iteration as 8 envs x 128 steps
# (episodes last at most 90 steps). The PPO expert update (the paper's choice for driving; the measured runs used
# it). expert_divergence_coef as for the gridworlds: an expert that knows whether a child is there could otherwise
# learn to speed past the truck when there is none, which the trainee cannot copy.
a2d_envs/OccludedPedestrianDiscrete-v0: &driving
  n_timesteps: !!float 1e5
  policy: MultiInputPolicy
  expert_keys: [state]
  trainee_keys: [image]
  expert_update: ppo
  expert_divergence_coef: 1.0
  n_envs: 8
  n_steps: 128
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

# The same task as LavaGapS7-View3 seen in pixels: the trainee reads the RGB `image` through the small CNN, whose
# patches are the 12-px cells a2d_envs draws (one cell per patch).
a2d_envs/MiniGrid-LavaGapS7-RGB-v0:
  <<: *external
  n_timesteps: !!float 2e5
  env_kwargs:
    observation_keys: [state, image]
  trainee_keys: [image]
  policy_kwargs: "dict(trainee_kwargs=dict(features_extractor_class='sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor', features_extractor_kwargs=dict(patch_size=12)))"

a2d_envs/MiniGrid-MemoryS7-View3-Stack4-v0:
  <<: *external
  n_timesteps: !!float 3e5

a2d_envs/CartPole-HiddenVelocity-v0:
  <<: *external
  n_timesteps: !!float 1e5

a2d_envs/Pendulum-HiddenVelocity-v0:
  <<: *external
  n_timesteps: !!float 2e5
