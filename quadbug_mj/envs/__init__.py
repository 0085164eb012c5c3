"""Environments of the navigation task: Gymnasium and dm_env.

The top layer beside the command line: it flies missions (:mod:`quadbug_mj.mission`)
one control period a step. Interface:

* :class:`NavigateEnv` (Gymnasium; ``gymnasium`` is the ``envs`` extra), registered
  on import as ``quadbug/Navigate-v0`` (the families mixed, calm world, velocity
  actions) and the variants ``quadbug/Navigate-{Boxes,Forest,City,Rooms}-v0`` (one
  family) and ``quadbug/Navigate-Disturbed-v0`` /
  ``quadbug/Navigate-{Family}-Disturbed-v0`` (:data:`DISTURBED_WORLD`; ``world=`` also
  takes the named worlds of ``quadbug fly --world``); every keyword of
  :class:`TaskSettings` goes through ``gymnasium.make``;
* :class:`NavigateDmEnv` (dm_env, which dm-control brings);
* :class:`NavigationTask`, :class:`TaskSettings`, :class:`RewardSettings`: the task
  itself (:mod:`.task`: spaces, reward, ends, the BARN score);
* :class:`PlannerPolicy`: a planner as a policy of the ``"reference"`` action.
"""

from quadbug_mj.lazy import lazy_exports

_EXPORTS = {
    **dict.fromkeys(("NavigationTask", "TaskSettings", "RewardSettings", "ACTIONS", "WORLDS", "barn_score",
                     "DISTURBED_WORLD"), "task"),
    "NavigateEnv": "gymnasium_env",
    "NavigateDmEnv": "dm",
    "PlannerPolicy": "policies",
}
__all__ = sorted(_EXPORTS) + ["ENV_IDS"]
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

#: The registered Gymnasium ids and the task keywords of each.
ENV_IDS: dict[str, dict[str, str]] = {"quadbug/Navigate-v0": {}, "quadbug/Navigate-Disturbed-v0": {"world": "disturbed"}}
for _family in ("boxes", "forest", "city", "rooms"):
    ENV_IDS[f"quadbug/Navigate-{_family.title()}-v0"] = {"family": _family}
    ENV_IDS[f"quadbug/Navigate-{_family.title()}-Disturbed-v0"] = {"family": _family, "world": "disturbed"}


def _register() -> None:
    try:
        import gymnasium
    except ImportError:  # the dm_env environment and the task work without it
        return
    for env_id, kwargs in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(id=env_id, entry_point="quadbug_mj.envs.gymnasium_env:NavigateEnv", kwargs=kwargs)


_register()
