"""The comparisons the experiment runner knows, as data: env *families* (suites), their envs and their methods.

A family lists its envs (short names for folders and the command line, their Gymnasium ids, the keys the trainee
reads and the range of an episode's return), its methods (which rl-zoo entry, which observation keys, which
entry overrides make the method that method, whether it starts from an expert) and its evaluation protocol.
The runner (:mod:`a2d_experiments.runner`) and the report (:mod:`a2d_experiments.report`) read these
tables; this module imports nothing but the standard library, so that figures and tables can use the data
without the runner.
"""

from dataclasses import dataclass, field
from typing import Any

#: Hyperparameters whose values are observation keys: a family's ``key_map`` renames the keys in them too
KEY_ARGUMENTS = ("expert_keys", "trainee_keys", "actor_keys", "critic_keys", "privileged_keys")


@dataclass(frozen=True)
class Method:
    """One curve of a comparison.

    :param label: Name in tables and figures
    :param algo: rl-zoo algorithm whose ``zoo_configs`` entry holds the hyperparameters
    :param observation_keys: Keys the env returns (renamed per env by :attr:`EnvConfig.key_map`)
    :param hyperparams: Entry overrides (before rl-zoo's conversion) that make the method what it is
    :param expert: Where a frozen or initial expert comes from: ``None``, ``"rl_mdp"`` (the RL (MDP) run of the
        same env and seed saves it) or ``"privileged_driver"`` (the driving scenario's hand-coded driver,
        behaviour-cloned into an SB3 policy in the run)
    :param sees_state: Whether the evaluated policy sees the full state (its target is then the MDP optimum)
    """

    label: str
    algo: str
    observation_keys: tuple[str, ...]
    hyperparams: dict[str, Any] = field(default_factory=dict)
    expert: str | None = None
    sees_state: bool = False

    @property
    def needs_expert(self) -> bool:
        """Whether the method starts from the expert that the RL (MDP) run of its env and seed saves."""
        return self.expert == "rl_mdp"


@dataclass(frozen=True)
class EnvConfig:
    """One env of a family.

    :param env_id: Gymnasium id
    :param return_range: Lowest and highest possible episode return (``None`` where the report does not use it)
    :param key_map: Renames of the methods' observation keys on this env (e.g. the trainee's ``"view"`` is an
        ``"image"`` on an RGB id)
    :param requires: Distributions the env is simulated by, whose versions its results record
    :param reference_returns: Returns the report compares the methods with (name -> episode return, e.g. the
        optimum with memory), the first one the target; each is the env's own, derived and tested in ``a2d_envs``
    :param target_tolerance: A run reaches the target when its final return is at least the target minus this
    :param reference_drivers: Hand-coded drivers of a driving id (``a2d_envs.driving``) whose scores, as
        ``benchmarks/drivers.py`` measures them, the report shows beside the methods', the first one the target
    :param eval_episodes: Episodes of an evaluation during training on this env (``None``: its family's)
    :param return_bounds: Lowest and highest return one episode can have, where ``return_range`` is not given (it
        is those bounds where it is): no evaluation's mean return lies outside them, and a run whose data does is
        damaged (:func:`a2d_experiments.storage.check_run`)
    """

    env_id: str
    return_range: tuple[float, float] | None = None
    key_map: dict[str, str] = field(default_factory=dict)
    requires: tuple[str, ...] = ()
    reference_returns: dict[str, float] = field(default_factory=dict)
    target_tolerance: float = 0.0
    reference_drivers: tuple[str, ...] = ()
    eval_episodes: int | None = None
    return_bounds: tuple[float, float] | None = None

    @property
    def possible_returns(self) -> tuple[float, float] | None:
        """The lowest and highest return one episode can have (``None``: not known)."""
        return self.return_bounds if self.return_bounds is not None else self.return_range


@dataclass(frozen=True)
class Family:
    """A suite of envs and methods run and reported together.

    :param name: ``--suite`` name
    :param envs: Short env name (``--env``, run folders) -> env
    :param methods: Method name (``--methods``, run folders) -> method
    :param groups: ``--methods`` shorthands
    :param default_methods: ``--methods`` when none is given
    :param eval_freq: Interactions between evaluations
    :param eval_interactions: Env steps an evaluation stops after (``None``: it waits for its episodes)
    :param eval_episodes: Episodes of an evaluation (at most, with ``eval_interactions``)
    :param final_eval_episodes: Episodes of the final evaluation
    :param balanced_eval: Whether every evaluation env contributes the same number of episodes (so that long
        episodes are not under-represented); the paper's gridworld protocol counts the episodes that end first
    :param expert_budget: Interactions of RL (MDP) after which its policy is saved as the expert of the methods
        that start from one; ``None``: its whole budget
    :param final_evaluation: ``"returns"`` (episode returns) or ``"driving"`` (the driving scenario's metrics on
        seeded episodes as well)
    :param report_metric: ``result.json`` key the report ranks methods by
    :param normalisation: How the report's aggregate normalises an env's returns: ``"return_range"`` (0 its
        lowest possible return, 1 its highest: :attr:`EnvConfig.return_range`) or ``"random_oracle"`` (0 the
        uniformly random policy's mean return, as ``benchmarks/random_returns.py`` measures it, 1 the median final
        return of the privileged oracle, the suite's ``rl_mdp`` runs): for envs whose best return is not known
    :param recommended: The A2D method the docs recommend for the suite's kind of task, which its report compares
        with the best baseline on the view
    """

    name: str
    envs: dict[str, EnvConfig]
    methods: dict[str, Method]
    groups: dict[str, tuple[str, ...]]
    default_methods: str
    eval_freq: int
    eval_interactions: int | None
    eval_episodes: int
    final_eval_episodes: int
    balanced_eval: bool
    expert_budget: int | None
    final_evaluation: str = "returns"
    report_metric: str = "final_trainee_return"
    normalisation: str = "return_range"
    recommended: str = "a2d"

    def env_eval_episodes(self, env: str) -> int:
        """Episodes of an evaluation during training on ``env``: the env's own number, else the family's."""
        own = self.envs[env].eval_episodes
        return own if own is not None else self.eval_episodes

    def method_settings(self, method: str, env: str) -> tuple[tuple[str, ...], dict[str, Any]]:
        """The observation keys and entry overrides of ``method`` on ``env``, with the env's key renames applied.

        :param method: Method name
        :param env: Short env name
        :return: the keys the env returns and the overrides
        """
        key_map = self.envs[env].key_map
        spec = self.methods[method]
        keys = tuple(key_map.get(key, key) for key in spec.observation_keys)
        hyperparams = {
            name: [key_map.get(key, key) for key in value] if name in KEY_ARGUMENTS else value
            for name, value in spec.hyperparams.items()
        }
        return keys, hyperparams

    def expand_methods(self, names: str) -> list[str]:
        """``"main,ail"`` -> method names, groups expanded, in order, without repeats.

        :raises ValueError: naming the unknown methods and the choices
        """
        methods: list[str] = []
        for name in names.split(","):
            expanded = self.groups.get(name, (name,))
            unknown = [method for method in expanded if method not in self.methods]
            if unknown:
                raise ValueError(
                    f"Unknown method {unknown} in the {self.name} suite: choose from {list(self.methods)} "
                    f"or a group {list(self.groups)}"
                )
            methods += [method for method in expanded if method not in methods]
        return methods


# ----- gridworld: the paper's Figs. 3-5 and appendix B -----

_GRIDWORLD_METHODS: dict[str, Method] = {
    "rl_mdp": Method("RL (MDP)", "ppo", ("state",), sees_state=True),
    "rl_image": Method("RL (Image)", "ppo", ("image",)),
    "rl_compact": Method("RL (Compact)", "ppo", ("compact",)),
    "rl_asym": Method("RL (Asym)", "asym_ppo", ("state", "image"), {"actor_keys": ["image"], "critic_keys": ["state"]}),
    # The gridworlds' A2D entries are A2DTRPO's (the paper's update there); AIL's expert is frozen, so its update
    # is never run and it takes the same entry
    "ail": Method(
        "AIL", "a2d_trpo", ("state", "image"), {"trainee_keys": ["image"], "train_expert": False}, expert="rl_mdp"
    ),
    "pre_enc": Method(
        "Pre-Enc", "asym_ppo", ("state", "image"), {"actor_keys": ["image"], "critic_keys": ["state"]}, expert="rl_mdp"
    ),
    "a2d_image": Method("A2D (Image)", "a2d_trpo", ("state", "image"), {"trainee_keys": ["image"]}),
    "a2d_compact": Method("A2D (Compact)", "a2d_trpo", ("state", "compact"), {"trainee_keys": ["compact"]}),
    "a2d_compact_q": Method(
        "A2D (Compact, Q)", "a2d_trpo", ("state", "compact"), {"trainee_keys": ["compact"], "use_q": True}
    ),
    # The newest peer: Tiger Door is GPO's own didactic task
    "gpo_image": Method("GPO (Image)", "gpo", ("state", "image"), {"trainee_keys": ["image"]}),
    "gpo_compact": Method("GPO (Compact)", "gpo", ("state", "compact"), {"trainee_keys": ["compact"]}),
}

#: The lowest and highest return of one gridworld episode. Every step costs 2 and an episode lasts at most 100
#: steps, the last of which may enter the hazard (100 more): -300. The goal pays 20 after the fewest moves that
#: reach it in some layout: 4 straight across Frozen Lake (when the ice is not on that row), 7 in Tiger Door, d in
#: Tiger Door d
GRIDWORLD_RETURNS = {
    "FrozenLake": (-300.0, 12.0),
    "TigerDoor": (-300.0, 6.0),
    "TigerDoor1": (-300.0, 18.0),
    "TigerDoor2": (-300.0, 16.0),
    "TigerDoor3": (-300.0, 14.0),
}

GRIDWORLD = Family(
    name="gridworld",
    envs={name: EnvConfig(f"a2d_envs/{name}-v0", return_bounds=bounds) for name, bounds in GRIDWORLD_RETURNS.items()},
    methods=_GRIDWORLD_METHODS,
    # main: the paper's Fig. 3
    groups={
        "main": ("rl_mdp", "rl_asym", "ail", "pre_enc", "rl_image", "a2d_image", "a2d_compact"),
        "all": tuple(_GRIDWORLD_METHODS),
    },
    default_methods="main",
    # The paper's protocol: the stochastic policy over at most 500 episodes or 2000 interactions
    eval_freq=20_000,
    eval_interactions=2000,
    eval_episodes=500,
    final_eval_episodes=2000,
    balanced_eval=False,
    # 60 iterations of 2048 interactions: where the RL (MDP) policy has converged on both gridworlds
    expert_budget=122_880,
)

# ----- driving: the paper's Fig. 6, the occluded-pedestrian scenario -----

_HIGHWAY = ("highway-env",)
#: The lowest and highest return of one driving episode: a step pays at most 1 (the speed factor times the lane
#: factor, each in [0, 1]) over at most 90 steps; a collision or leaving the road costs 50, once, and ends it
DRIVING_RETURNS = (-50.0, 90.0)
_DRIVING_METHODS: dict[str, Method] = {
    "a2d": Method("A2D (image)", "a2d", ("state", "image")),
    # The paper's AIL: the trainee imitates a frozen expert, here the hand-coded driver cloned into a policy
    "ail": Method("AIL (image)", "a2d", ("state", "image"), {"train_expert": False}, expert="privileged_driver"),
    # Not in the paper: A2D whose expert starts from that clone, to separate learning the MDP from adapting to
    # the trainee when the budget is small
    "a2d_pretrained": Method(
        "A2D (image), expert from the clone", "a2d", ("state", "image"), expert="privileged_driver"
    ),
    "rl_mdp": Method("RL (MDP, state)", "ppo", ("state",), sees_state=True),
    "rl_image": Method("RL (image)", "ppo", ("image",)),
}

DRIVING = Family(
    name="driving",
    envs={
        "OccludedPedestrianDiscrete": EnvConfig(
            "a2d_envs/OccludedPedestrianDiscrete-v0", requires=_HIGHWAY, return_bounds=DRIVING_RETURNS
        ),
        "OccludedPedestrian": EnvConfig(
            "a2d_envs/OccludedPedestrian-v0", requires=_HIGHWAY, return_bounds=DRIVING_RETURNS
        ),
    },
    methods=_DRIVING_METHODS,
    groups={"paper": ("a2d", "ail", "rl_mdp", "rl_image"), "all": tuple(_DRIVING_METHODS)},
    default_methods="all",
    # The scenario is slow to simulate: few, short evaluations during training, the paper's metrics at the end
    eval_freq=20_480,
    eval_interactions=None,
    eval_episodes=16,
    final_eval_episodes=100,
    balanced_eval=True,
    expert_budget=None,
    final_evaluation="driving",
)

# ----- external: MiniGrid and classic control through a2d_envs' wrappers -----

#: The trainee's key on the symbolic ids is ``"view"``; on the RGB id the same role is an ``"image"``
_RGB = {"view": "image"}
_MINIGRID = ("minigrid",)
#: Pendulum's reward is at least -(pi^2 + 0.1 * 8^2 + 0.001 * 2^2) per step, over its 200 steps
PENDULUM_MIN_RETURN = -(3.141592653589793**2 + 0.1 * 8**2 + 0.001 * 2**2) * 200

_EXTERNAL_METHODS: dict[str, Method] = {
    # The entries hold only what is specific to the env (keys, rollout shape, budget, the RGB id's CNN): A2D is its
    # constructor's defaults, what a user gets without tuning
    "a2d": Method("A2D", "a2d", ("state", "view"), {"expert_keys": ["state"], "trainee_keys": ["view"]}),
    "ppo_view": Method("PPO (view)", "ppo", ("view",)),
    "rl_asym": Method("RL (Asym)", "asym_ppo", ("state", "view"), {"actor_keys": ["view"], "critic_keys": ["state"]}),
    "ail": Method(
        "AIL",
        "a2d",
        ("state", "view"),
        {"expert_keys": ["state"], "trainee_keys": ["view"], "train_expert": False},
        expert="rl_mdp",
    ),
    "rl_mdp": Method("RL (MDP)", "ppo", ("state",), sees_state=True),
}

EXTERNAL = Family(
    name="external",
    envs={
        "LavaGapS7-View3": EnvConfig("a2d_envs/MiniGrid-LavaGapS7-View3-v0", (0.0, 1.0), requires=_MINIGRID),
        "LavaCrossingS9N1-View3": EnvConfig(
            "a2d_envs/MiniGrid-LavaCrossingS9N1-View3-v0", (0.0, 1.0), requires=_MINIGRID
        ),
        "DoorKey-5x5-View3": EnvConfig("a2d_envs/MiniGrid-DoorKey-5x5-View3-v0", (0.0, 1.0), requires=_MINIGRID),
        "LavaGapS7-RGB": EnvConfig("a2d_envs/MiniGrid-LavaGapS7-RGB-v0", (0.0, 1.0), key_map=_RGB, requires=_MINIGRID),
        # A policy on the view picks one of the two objects at random once its 4 frames no longer show the first, so
        # returns level off near one half, where an episode either succeeds or fails: the widest spread a [0, 1]
        # return can have. More episodes per evaluation keep that noise small next to the gap between such a plateau
        # and the interactions-to-target threshold, which would otherwise decide when a run first crosses it
        "MemoryS7-View3-Stack4": EnvConfig(
            "a2d_envs/MiniGrid-MemoryS7-View3-Stack4-v0", (0.0, 1.0), requires=_MINIGRID, eval_episodes=256
        ),
        "CartPole-HiddenVelocity": EnvConfig("a2d_envs/CartPole-HiddenVelocity-v0", (0.0, 500.0)),
        "Pendulum-HiddenVelocity": EnvConfig("a2d_envs/Pendulum-HiddenVelocity-v0", (PENDULUM_MIN_RETURN, 0.0)),
    },
    methods=_EXTERNAL_METHODS,
    groups={"all": tuple(_EXTERNAL_METHODS)},
    default_methods="all",
    # CartPole's episodes last up to 500 steps: evaluations wait for whole episodes instead of stopping after a
    # number of interactions, and every env contributes equally
    eval_freq=10_240,
    eval_interactions=None,
    eval_episodes=32,
    final_eval_episodes=200,
    balanced_eval=True,
    # AIL imitates the expert RL (MDP) ends with, as the gridworld AIL imitates a converged one
    expert_budget=None,
)

# ----- memory: POMDPs in which the trainee must remember what it saw -----

_MEMORY_TRAINEE = {"expert_keys": ["state"], "trainee_keys": ["view"]}
_MEMORY_METHODS: dict[str, Method] = {
    "recurrent_a2d": Method("A2D (LSTM)", "recurrent_a2d", ("state", "view"), _MEMORY_TRAINEE),
    "a2d": Method("A2D (feed-forward)", "a2d", ("state", "view"), _MEMORY_TRAINEE),
    # rl-zoo's frame_stack wraps the env in VecFrameStack, which stacks every key; the expert reads the state alone
    "a2d_stack4": Method("A2D (4 frames)", "a2d", ("state", "view"), {**_MEMORY_TRAINEE, "frame_stack": 4}),
    "recurrent_ppo": Method("RecurrentPPO (view)", "ppo_lstm", ("view",)),
    # The paper's AIL with a recurrent trainee: it imitates the frozen RL (MDP) expert
    "recurrent_ail": Method(
        "AIL (LSTM)", "recurrent_a2d", ("state", "view"), {**_MEMORY_TRAINEE, "train_expert": False}, expert="rl_mdp"
    ),
    "rl_mdp": Method("RL (MDP)", "ppo", ("state",), sees_state=True),
}

MEMORY = Family(
    name="memory",
    envs={
        # Its returns lie between -300 (the tiger at the last of 100 steps) and the MDP optimum 12; the
        # trainee's view is the `compact` key
        # The optima are TigerDoorMemoryEnv's (pomdp_optimum, memoryless_optimum, mdp_optimum); 0.3 is the
        # gridworld figure's tolerance
        "TigerDoorMemory": EnvConfig(
            "a2d_envs/TigerDoorMemory-v0",
            (-300.0, 12.0),
            key_map={"view": "compact"},
            reference_returns={"optimum with memory": 4.0, "best memoryless": -48.0, "MDP optimum": 12.0},
            target_tolerance=0.3,
        ),
        # The optima are a2d_envs.external.minigrid_memory_optima(7) (returns 1 - 0.9 * steps / 245 over the
        # starts: 8.25 steps on average with memory, 4.5 for the MDP's shortest routes, half of that one's return
        # without memory); 0.05 is 5 % of the return range
        "MemoryS7-View3": EnvConfig(
            "a2d_envs/MiniGrid-MemoryS7-View3-v0",
            (0.0, 1.0),
            requires=_MINIGRID,
            reference_returns={
                "optimum with memory": 1 - 0.9 * 8.25 / 245,
                "best memoryless": 0.5 * (1 - 0.9 * 4.5 / 245),
                "MDP optimum": 1 - 0.9 * 4.5 / 245,
            },
            target_tolerance=0.05,
        ),
    },
    methods=_MEMORY_METHODS,
    groups={"all": tuple(_MEMORY_METHODS)},
    default_methods="all",
    # The gridworld protocol: the stochastic policy over at most 500 episodes or 2000 interactions
    eval_freq=20_480,
    eval_interactions=2000,
    eval_episodes=500,
    final_eval_episodes=2000,
    balanced_eval=False,
    # AIL imitates the expert RL (MDP) ends with
    expert_budget=None,
    recommended="recurrent_a2d",
)

# The memory suite's methods on the driving scenario in which the child is seen for a moment and hidden again
# before it crosses, with the driving suite's protocol: few, short evaluations during training, and the paper's
# driving metrics (child collisions, completed routes) on seeded episodes at the end
MEMORY_DRIVING = Family(
    name="memory_driving",
    envs={
        # The optimum with memory is not known: the driver that remembers the glimpse is the target, beside the
        # drivers without memory (one whose own speed keeps the glimpse, one that slows near the truck in every
        # episode, one that reacts to what it sees now). 5 is 5 % of the returns' span from a collision at the
        # start (minus the collision penalty) to the route driven at the speed limit (50)
        "OccludedPedestrianGlimpseDiscrete": EnvConfig(
            "a2d_envs/OccludedPedestrianGlimpseDiscrete-v0",
            key_map={"view": "image"},
            requires=_HIGHWAY,
            reference_drivers=(
                "RememberingDriver",
                "InertialDriver",
                "CautiousDriver",
                "ReactiveDriver",
                "PrivilegedDriver",
            ),
            target_tolerance=5.0,
            return_bounds=DRIVING_RETURNS,
        ),
    },
    methods=_MEMORY_METHODS,
    groups={"all": tuple(_MEMORY_METHODS)},
    default_methods="all",
    eval_freq=DRIVING.eval_freq,
    eval_interactions=DRIVING.eval_interactions,
    eval_episodes=DRIVING.eval_episodes,
    final_eval_episodes=DRIVING.final_eval_episodes,
    balanced_eval=DRIVING.balanced_eval,
    expert_budget=None,
    final_evaluation="driving",
    recommended="recurrent_a2d",
)

# ----- control: MuJoCo locomotion with the velocities hidden, and noisy positions -----

_MUJOCO = ("mujoco",)
_VIEW_TRAINEE = {"expert_keys": ["state"], "trainee_keys": ["view"]}
# The feed-forward methods' entries give them the last 4 frames of the view (positions, from which velocities can
# be estimated); the recurrent ones read one frame into their LSTM. Every entry of an env has one budget and one
# rollout shape, with VecNormalize (observations and rewards), as locomotion is usually run
_CONTROL_METHODS: dict[str, Method] = {
    "a2d": Method("A2D (4 frames)", "a2d", ("state", "view"), _VIEW_TRAINEE),
    "recurrent_a2d": Method("A2D (LSTM)", "recurrent_a2d", ("state", "view"), _VIEW_TRAINEE),
    "gpo": Method("GPO (4 frames)", "gpo", ("state", "view"), _VIEW_TRAINEE),
    "ppo_view": Method("PPO (view, 4 frames)", "ppo", ("view",)),
    "recurrent_ppo": Method("RecurrentPPO (view)", "ppo_lstm", ("view",)),
    "rl_asym": Method(
        "RL (Asym, 4 frames)", "asym_ppo", ("state", "view"), {"actor_keys": ["view"], "critic_keys": ["state"]}
    ),
    "rl_mdp": Method("RL (MDP, oracle)", "ppo", ("state",), sees_state=True),
    # The paper's AIL: the trainee (4 frames) imitates the frozen RL (MDP) expert, which reads the state scaled with
    # the VecNormalize statistics it was trained under, committed with it (a2d_experiments.normalisation); the
    # run's own VecNormalize scales the view alone
    "ail": Method(
        "AIL (4 frames)", "a2d", ("state", "view"), {**_VIEW_TRAINEE, "train_expert": False}, expert="rl_mdp"
    ),
}


def _control_envs() -> dict[str, EnvConfig]:
    names = {}
    for task in ("Hopper", "HalfCheetah", "Ant"):
        for suffix in ("", "-Noise0.1"):
            names[f"{task}P{suffix}"] = EnvConfig(f"a2d_envs/{task}P{suffix}-v0", requires=_MUJOCO)
    return names


CONTROL = Family(
    name="control",
    envs=_control_envs(),
    methods=_CONTROL_METHODS,
    groups={
        "all": tuple(_CONTROL_METHODS),
        # What a user would run instead of A2D, and the oracle: none depends on A2D's settings
        "baselines": ("ppo_view", "recurrent_ppo", "rl_asym", "rl_mdp"),
        "feed_forward": ("a2d", "gpo", "ppo_view", "rl_asym", "rl_mdp", "ail"),
        "recurrent": ("recurrent_a2d", "recurrent_ppo"),
    },
    default_methods="all",
    # Episodes last up to 1000 steps: few evaluation episodes, rarely, and whole episodes from every env
    eval_freq=51_200,
    eval_interactions=None,
    eval_episodes=10,
    final_eval_episodes=50,
    balanced_eval=True,
    expert_budget=None,
    normalisation="random_oracle",
)

# ----- popgym: POPGym's memory tasks, the hidden state privileged -----

_POPGYM = ("popgym",)
_POPGYM_METHODS: dict[str, Method] = {
    "recurrent_a2d": Method("A2D (LSTM)", "recurrent_a2d", ("state", "view"), _VIEW_TRAINEE),
    "a2d": Method("A2D (feed-forward)", "a2d", ("state", "view"), _VIEW_TRAINEE),
    "gpo": Method("GPO (feed-forward)", "gpo", ("state", "view"), _VIEW_TRAINEE),
    "recurrent_gpo": Method("GPO (LSTM)", "recurrent_gpo", ("state", "view"), _VIEW_TRAINEE),
    "ppo_view": Method("PPO (view)", "ppo", ("view",)),
    "recurrent_ppo": Method("RecurrentPPO (view)", "ppo_lstm", ("view",)),
    "rl_asym": Method("RL (Asym)", "asym_ppo", ("state", "view"), {"actor_keys": ["view"], "critic_keys": ["state"]}),
    "recurrent_ail": Method(
        "AIL (LSTM)", "recurrent_a2d", ("state", "view"), {**_VIEW_TRAINEE, "train_expert": False}, expert="rl_mdp"
    ),
    "rl_mdp": Method("RL (MDP, oracle)", "ppo", ("state",), sees_state=True),
}

#: The POPGym tasks of the suite (``a2d_envs.popgym_tasks.POPGYM_TASKS``, Easy)
POPGYM_SUITE_TASKS = (
    "RepeatPreviousEasy",
    "CountRecallEasy",
    "AutoencodeEasy",
    "ConcentrationEasy",
    "MineSweeperEasy",
    "BattleshipEasy",
    "PositionOnlyCartPoleEasy",
    "NoisyPositionOnlyPendulumEasy",
)

POPGYM = Family(
    name="popgym",
    envs={task: EnvConfig(f"a2d_envs/PopGym-{task}-v0", requires=_POPGYM) for task in POPGYM_SUITE_TASKS},
    methods=_POPGYM_METHODS,
    groups={
        "all": tuple(_POPGYM_METHODS),
        "baselines": ("ppo_view", "recurrent_ppo", "rl_asym", "rl_mdp"),
        "recurrent": ("recurrent_a2d", "recurrent_gpo", "recurrent_ppo", "recurrent_ail"),
    },
    default_methods="all",
    eval_freq=20_480,
    eval_interactions=None,
    eval_episodes=64,
    final_eval_episodes=200,
    balanced_eval=True,
    expert_budget=None,
    normalisation="random_oracle",
    recommended="recurrent_a2d",
)

#: ``--suite`` -> family
FAMILIES: dict[str, Family] = {
    family.name: family for family in (GRIDWORLD, DRIVING, EXTERNAL, MEMORY, MEMORY_DRIVING, CONTROL, POPGYM)
}


def possible_returns(env: str, suite: str | None = None) -> tuple[float, float] | None:
    """The lowest and highest return one episode of ``env`` can have (:attr:`EnvConfig.possible_returns`).

    :param env: Short env name (a run folder's)
    :param suite: Its family, where known; else the first family that has an env of that name
    :return: the bounds, or ``None`` for an env no family has or whose bounds are not known
    """
    families = [FAMILIES[suite]] if suite is not None and suite in FAMILIES else list(FAMILIES.values())
    for family in families:
        if env in family.envs:
            return family.envs[env].possible_returns
    return None
