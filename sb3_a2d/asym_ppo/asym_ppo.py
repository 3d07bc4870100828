"""Asymmetric PPO: PPO whose actor reads the deployable keys and whose value function reads the privileged ones."""

from collections.abc import Sequence
from typing import Any, ClassVar, TypeVar

from stable_baselines3 import PPO
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback

from sb3_a2d.asym_ppo.policies import MultiInputPolicy
from sb3_a2d.common.asymmetric.policies import AsymmetricActorCriticPolicy

SelfAsymmetricPPO = TypeVar("SelfAsymmetricPPO", bound="AsymmetricPPO")


class AsymmetricPPO(PPO):
    """PPO with an asymmetric actor-critic (the paper's "RL (Asym)"; Pinto et al., 2018).

    The actor sees only ``actor_keys`` (e.g. the image, what is deployed); the value function, used only during
    training, sees ``critic_keys`` (e.g. the simulator's state), which lowers the variance of the advantages. It
    is SB3's PPO in every other respect (same arguments, logger, callbacks, save/load); ``model.predict`` needs
    only the actor's keys. The keys are the policy's (``policy.keys``, an
    :class:`~sb3_a2d.common.asymmetric.keys.AsymmetricKeys`): the arguments here are handed to it.

    :param policy: ``"MultiInputPolicy"`` (``AsymmetricActorCriticPolicy``) or a subclass of it
    :param env: A Dict-observation environment holding both key sets
    :param actor_keys: Observation keys of the actor (default: ``policy_kwargs["actor_keys"]``, else ``("image",)``)
    :param critic_keys: Observation keys of the value function (default: ``policy_kwargs["critic_keys"]``, else
        ``("state",)``)
    :param kwargs: Any argument of SB3's ``PPO``
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"MultiInputPolicy": MultiInputPolicy}

    def __init__(
        self,
        policy: str | type[AsymmetricActorCriticPolicy],
        env: GymEnv | str,
        actor_keys: Sequence[str] | None = None,
        critic_keys: Sequence[str] | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        **kwargs: Any,
    ) -> None:
        policy_kwargs = dict(policy_kwargs or {})
        for name, keys, default in (("actor_keys", actor_keys, ("image",)), ("critic_keys", critic_keys, ("state",))):
            if keys is not None and name in policy_kwargs and tuple(policy_kwargs[name]) != tuple(keys):
                raise ValueError(
                    f"{name} is given twice with different values: {list(keys)} as AsymmetricPPO's argument and "
                    f"{list(policy_kwargs[name])} in policy_kwargs. Pass it once."
                )
            policy_kwargs[name] = tuple(keys if keys is not None else policy_kwargs.get(name, default))
        super().__init__(policy, env, policy_kwargs=policy_kwargs, **kwargs)

    policy: AsymmetricActorCriticPolicy

    @property
    def actor_keys(self) -> tuple[str, ...]:
        """The keys the actor reads."""
        return self.policy.keys["actor"]

    @property
    def critic_keys(self) -> tuple[str, ...]:
        """The keys the value function reads."""
        return self.policy.keys["critic"]

    def learn(
        self: SelfAsymmetricPPO,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1,
        tb_log_name: str = "AsymmetricPPO",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfAsymmetricPPO:
        """PPO's ``learn``; its TensorBoard runs are named ``AsymmetricPPO_<n>``, not ``PPO_<n>``."""
        return super().learn(
            total_timesteps=total_timesteps,
            callback=callback,
            log_interval=log_interval,
            tb_log_name=tb_log_name,
            reset_num_timesteps=reset_num_timesteps,
            progress_bar=progress_bar,
        )
