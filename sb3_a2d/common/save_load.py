"""How an A2D model is saved and loaded (a mixin of :class:`~sb3_a2d.common.a2d_algorithm.A2DAlgorithm`): SB3's
``save``/``load``/``set_parameters`` with this package's guarantees, and the trainee's export for deployment.

- ``save`` and ``save_trainee`` refuse non-finite parameters and are atomic
  (:func:`~sb3_a2d.common.save_util.save_atomically`);
- ``load`` checks the file before SB3 unpickles anything (:func:`~sb3_a2d.common.save_util.check_model_file`),
  refuses keys other than the saved ones, and refuses non-finite parameters;
- ``export_trainee`` writes the trainee without pickle (:mod:`sb3_a2d.common.export`).

Loading runs code from the file (SB3's ``load`` unpickles): load only files you trust.
"""

import json
import pathlib
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import numpy as np
import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy
from stable_baselines3.common.type_aliases import GymEnv

from sb3_a2d.common import export as trainee_export
from sb3_a2d.common.data_checks import (
    check_finite_parameters,
)
from sb3_a2d.common.mixin import AlgorithmMixin
from sb3_a2d.common.save_util import (
    ParameterMismatchError,
    check_model_file,
    save_atomically,
    saved_network_arguments,
)
from sb3_a2d.common.torch_layers import KeywiseExtractor
from sb3_a2d.common.validation import (
    check_arguments_given,
)

if TYPE_CHECKING:
    from sb3_a2d.common.asymmetric.keys import AsymmetricKeys
    from sb3_a2d.common.asymmetric.policies import A2DPolicy
    from sb3_a2d.common.validation import (
        Rule,
    )

SelfA2DSaveLoad = TypeVar("SelfA2DSaveLoad", bound="A2DSaveLoad")


class A2DSaveLoad(AlgorithmMixin):  # type: ignore[misc,valid-type]
    """Saving, loading and exporting an A2D model."""

    use_q: bool
    argument_rules: ClassVar[tuple["Rule", ...]]
    if TYPE_CHECKING:
        policy: A2DPolicy
        expert: ActorCriticPolicy
        trainee: ActorCriticPolicy

        @property
        def network_keys(self) -> AsymmetricKeys: ...

        def _networks(self) -> dict[str, th.nn.Module]: ...

    def save_trainee(self, path: str) -> None:
        """Write the trainee as a plain SB3 policy file, to deploy on the trainee's keys alone.

        ``type(model.trainee).load(path)`` returns an ``ActorCriticPolicy`` whose observation space holds only the
        trainee keys; its ``predict({"image": ...})`` equals ``model.predict(full_observation)``. The file is written
        beside ``path`` and renamed over it, so a failed save leaves the previous file whole.
        """
        check_finite_parameters(type(self).__name__, {"trainee": self.trainee}, "save_trainee")
        trainee = self.trainee

        def write(target: Any) -> None:
            # BasePolicy.save (SB3, MIT), with share_features_extractor, which SB3's constructor parameters leave
            # out: without it, load builds one extractor for a trainee that has two, and the actor gets the critic's
            data = {
                **trainee._get_constructor_parameters(),
                "share_features_extractor": trainee.share_features_extractor,
            }
            th.save({"state_dict": trainee.state_dict(), "data": data}, target)

        save_atomically(write, path)

    def export_trainee(self, path: str | pathlib.Path, custom_classes: Sequence[type] = ()) -> pathlib.Path:
        """Write the trainee without pickle, for deployment and sharing: a zip of its description (JSON) and its
        weights (safetensors), which :func:`~sb3_a2d.common.export.load_trainee` reads without running code from
        the file (:func:`~sb3_a2d.common.export.export_trainee`)."""
        return trainee_export.export_trainee(self.trainee, path, custom_classes)

    def export_trainee_torchscript(self, path: str | pathlib.Path) -> pathlib.Path:
        """Write the trainee's deterministic action as a TorchScript module, to deploy with PyTorch or libtorch
        without SB3 (:func:`~sb3_a2d.common.export.export_trainee_torchscript`)."""
        return trainee_export.export_trainee_torchscript(self.trainee, path)

    def save(self, path: Any, exclude: Iterable[str] | None = None, include: Iterable[str] | None = None) -> None:
        """SB3's ``save``, refusing a model whose parameters hold NaN or infinity, and atomic: the zip is written
        beside ``path`` and renamed over it, so a save that fails part-way (disk full, a killed process) leaves the
        previous file whole and loadable."""
        check_finite_parameters(type(self).__name__, self._networks(), "save")
        save_atomically(lambda target: super(A2DSaveLoad, self).save(target, exclude, include), path, suffix="zip")

    #: The arguments that decide which networks the policy has (the keys each one reads)
    _network_arguments = ("expert_keys", "trainee_keys", "expert_reads_trainee_keys", "use_q")

    def set_parameters(
        self,
        load_path_or_dict: str | dict[str, Any],
        exact_match: bool = True,
        device: th.device | str = "auto",
    ) -> None:
        """SB3's ``set_parameters``; parameters of networks on other keys raise a ``ValueError`` that says so (torch's
        error lists module names only)."""
        try:
            super().set_parameters(load_path_or_dict, exact_match=exact_match, device=device)
        except RuntimeError as error:
            if "state_dict" not in str(error):
                raise
            trunk_hint = ""
            if isinstance(getattr(self.expert, "features_extractor", None), KeywiseExtractor):
                trunk_hint = (
                    " This model's expert reads each key through a layer of its own (A2DPolicy's expert_trunk_dim, "
                    "64 by default); a model saved with one first layer over all the expert's keys (as every model "
                    "was before that default) loads with custom_objects={'policy_kwargs': {<its policy_kwargs>, "
                    "'expert_trunk_dim': None}}."
                )
            raise ParameterMismatchError(
                f"{type(self).__name__}: the parameters do not fit this model's networks, which read "
                f"{self.network_keys} (use_q={self.use_q}): they were saved by a model whose networks read other "
                "keys (or have another architecture). Build the model with the saved model's expert_keys, "
                f"trainee_keys, expert_reads_trainee_keys, use_q and policy_kwargs.{trunk_hint} Torch's error: "
                f"{' '.join(str(error).split())[:400]}"
            ) from error

    @classmethod
    def load(
        cls: type[SelfA2DSaveLoad],
        path: str | Any,
        env: GymEnv | None = None,
        device: th.device | str = "auto",
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        **kwargs: Any,
    ) -> SelfA2DSaveLoad:
        """SB3's ``load``; its keyword arguments are checked as the constructor's are (``_setup_model``). Keys
        (or ``use_q``) other than the saved model's raise a ``ValueError`` naming the values saved and asked for:
        the saved parameters belong to networks on the saved keys, and where the shapes happen to agree they
        would load without an error into networks that read something else."""
        check_model_file(path, cls)
        asked = {name: kwargs[name] for name in cls._network_arguments if name in kwargs}
        # Checked before they are compared: a string is refused, not compared with the saved keys
        check_arguments_given(asked, cls.argument_rules, cls.__name__)
        asked = {
            name: tuple(value) if name in ("expert_keys", "trainee_keys") else value for name, value in asked.items()
        }
        if asked:
            saved = saved_network_arguments(path, cls._network_arguments)
            changed = {name: value for name, value in asked.items() if value != saved[name]}
            if changed:
                raise ValueError(
                    f"{cls.__name__}.load: the model was saved with {saved}, but load was asked for {changed}: its "
                    "parameters belong to networks on the saved keys. Load it without these keyword arguments (or "
                    "with the saved values); to train on other keys, build a new model (expert=path reuses the "
                    "saved expert)."
                )
        try:
            model = super().load(path, env, device, custom_objects, print_system_info, force_reset, **kwargs)
        except json.JSONDecodeError as error:
            raise ValueError(
                f"{cls.__name__}.load: the 'data' of {path!r} is not the JSON that model.save() writes ({error}). "
                "Pass the path of a file written by model.save() (the file was not changed)."
            ) from error
        except (ParameterMismatchError, KeyError) as error:
            # SB3's load handles a ValueError of set_parameters as an old DQN file's and fails on a KeyError then
            mismatch = error if isinstance(error, ParameterMismatchError) else error.__context__
            if not isinstance(mismatch, ParameterMismatchError):
                raise
            raise mismatch from None
        check_finite_parameters(cls.__name__, model._networks(), f"as loaded from {path!r}")
        return model

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "imitation_buffer",
            "trainee_value_fit",
            "_pretrained_expert",
        ]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts = ["policy", "expert.optimizer", "trainee.optimizer", "imitation_optimizer"]
        if self.use_q:
            state_dicts.append("q_optimizer")
        return state_dicts, []

    def expert_predictor(self) -> "ExpertPredictor":
        """The expert as something to ``predict`` with, e.g. for ``evaluate_policy`` or rl-zoo's tools (it needs
        the expert's keys)."""
        return ExpertPredictor(self)

    def predict_expert(
        self,
        observation: dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """Act with the expert (needs the expert's keys); ``predict`` acts with the trainee."""
        return self.policy.predict_expert(observation, state, episode_start, deterministic)


class ExpertPredictor:
    """An A2D model's expert with SB3's ``predict`` signature (``model.predict`` acts with the trainee).

    :param model: The A2D model
    """

    def __init__(self, model: "A2DSaveLoad") -> None:
        self.model = model

    def predict(
        self,
        observation: dict[str, np.ndarray],
        state: tuple[np.ndarray, ...] | None = None,
        episode_start: np.ndarray | None = None,
        deterministic: bool = False,
    ) -> tuple[np.ndarray, tuple[np.ndarray, ...] | None]:
        """:meth:`A2DAlgorithm.predict_expert`."""
        return self.model.predict_expert(observation, state, episode_start, deterministic)


def constructor_kwargs(policy: ActorCriticPolicy) -> dict[str, Any]:
    """Keyword arguments that rebuild ``policy`` on its spaces (so a saved A2D model can rebuild its expert)."""
    kwargs = policy._get_constructor_parameters()
    for name in ("observation_space", "action_space", "lr_schedule", "use_sde"):
        kwargs.pop(name, None)
    return kwargs
