"""The egobridge policy, in LeRobot's file-name convention: ``configuration_egobridge`` (the
config), ``modeling_egobridge`` (the policy, routing both embodiments through a backbone),
``processor_egobridge`` (per-embodiment normalisation); the two backbones share one interface."""

from lerobot_egobridge.policy.configuration_egobridge import EgoBridgeConfig


def __getattr__(name: str):
    # The networks import torchvision and LeRobot's diffusion model; LeRobot loads them only when
    # a policy is built, and so do we.
    if name == "EgoBridgePolicy":
        from lerobot_egobridge.policy.modeling_egobridge import EgoBridgePolicy

        return EgoBridgePolicy
    if name == "make_egobridge_pre_post_processors":
        from lerobot_egobridge.policy.processor_egobridge import make_egobridge_pre_post_processors

        return make_egobridge_pre_post_processors
    raise AttributeError(name)


__all__ = ["EgoBridgeConfig", "EgoBridgePolicy", "make_egobridge_pre_post_processors"]
