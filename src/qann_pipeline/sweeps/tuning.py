"""Optuna tuning that starts from the defaults: the tuning studies' sweeper.

``hydra/sweeper=optuna`` (hydra-optuna-sweeper 1.3.0) with ``_target_`` set to
``hydra_plugins.qann_tuning.WarmStartOptunaSweeper`` (conf/study/tune_*.yaml; Hydra takes
sweepers only from the ``hydra_plugins`` namespace): before the first trial it enqueues
``sweep.warm_start`` (a mapping of tuned key -> value, Optuna's ``enqueue_trial``), so trial 0
runs the defaults and the tuned point can only be the defaults or one that did better on the
objective. Each plain key's warm-start value must equal the composed config's own value (a test
and the sweeper check it), so the first trial cannot silently drift from the defaults; a config
group key (``+point/net``) names the option that reproduces them.
"""

from __future__ import annotations

from typing import Any

from omegaconf import OmegaConf

from ..core.config import ConfigError


def warm_start_params(cfg) -> dict[str, Any]:
    """``sweep.warm_start`` of a composed config, checked: every key is a tuned one
    (``hydra.sweeper.params``) and every plain key's value equals the config's own."""
    ws = OmegaConf.select(cfg, "sweep.warm_start")
    if ws is None:
        return {}
    ws = OmegaConf.to_container(ws, resolve=True)
    if not isinstance(ws, dict):
        raise ConfigError(f"sweep.warm_start: expected a mapping of tuned key -> value, got {ws!r}")
    tuned = set(OmegaConf.to_container(OmegaConf.select(cfg, "hydra.sweeper.params") or {}, resolve=True))
    for key, value in ws.items():
        if tuned and key not in tuned:
            raise ConfigError(f"sweep.warm_start.{key}: not a tuned key (hydra.sweeper.params: {', '.join(sorted(tuned))})")
        if "/" not in key:
            own = OmegaConf.select(cfg, key)
            if own != value:
                raise ConfigError(f"sweep.warm_start.{key}: {value!r} is not the config's own value {own!r} "
                                  "(the first trial must be the defaults)")
    return ws


def tolerate_failed_trials(study) -> None:
    """Let a failed trial (a job that returned NaN: its config or input was bad, or its learner
    diverged) end as FAIL instead of ending the sweep. hydra-optuna-sweeper 1.3 tells Optuna the
    NaN, Optuna marks the trial FAIL and raises, and the sweeper then tells it again, as FAIL but
    with the values, which Optuna refuses ("Values were told ... TrialState.FAIL"): the whole study
    stopped at its first failed trial. Patched on ``study`` (an instance attribute): a FAIL is told
    without values, and not at all when the trial has already finished."""
    import optuna

    told = study.tell

    def tell(trial, values=None, state=None, **kwargs):
        if state == optuna.trial.TrialState.FAIL:
            number = trial if isinstance(trial, int) else trial.number
            done = [t for t in study.get_trials(deepcopy=False) if t.number == number and t.state.is_finished()]
            if done:
                return done[0]
            values = None
        if state is not None:
            kwargs["state"] = state
        return told(trial, values, **kwargs)

    study.tell = tell
