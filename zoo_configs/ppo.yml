# PPO baselines on the paper's gridworlds: `python -m sb3_a2d.train --algo ppo --env <id>`.
#
# RL (image): PPO on the trainee's deployable view alone. The env is asked for that key only (env_kwargs), since
# SB3's MultiInputPolicy reads every key it is given. Other views from the command line (they replace env_kwargs
# as a whole): --env-kwargs observation_keys:"['state']" is RL (MDP), observation_keys:"['compact']" RL (compact).
# The settings follow A2D's (gamma 0.995, lambda 0.9, 2048 steps per iteration as 8 envs x 256 steps); they are not tuned for PPO.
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
  batch_size: 64
  gamma: 0.995
  gae_lambda: 0.9
  ent_coef: 0.01
  policy_kwargs: "dict(features_extractor_class=get_class_by_name('sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor'))"

a2d_envs/FrozenLake-v0:
  <<: *gridworld

a2d_envs/TigerDoor1-v0:
  <<: *gridworld

a2d_envs/TigerDoor2-v0:
  <<: *gridworld

a2d_envs/TigerDoor3-v0:
  <<: *gridworld

# The occluded-pedestrian scenario: RL (image), and RL (MDP) with --env-kwargs observation_keys:"['state']";
# A2D's rollout shape (8 envs x 128 steps) and 4-px patches for the 48x48 image.
a2d_envs/OccludedPedestrianDiscrete-v0: &driving
  <<: *gridworld
  n_timesteps: !!float 1e5
  n_steps: 128
  policy_kwargs: "dict(features_extractor_class=get_class_by_name('sb3_a2d.common.torch_layers.SmallCNNCombinedExtractor'), features_extractor_kwargs=dict(patch_size=4))"

a2d_envs/OccludedPedestrian-v0:
  <<: *driving
