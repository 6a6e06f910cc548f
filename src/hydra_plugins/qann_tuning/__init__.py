"""The tuning studies' sweeper (conf/study/tune_*.yaml, ``hydra.sweeper._target_``): Hydra
instantiates sweepers only from classes defined under the ``hydra_plugins`` namespace. The
warm-start rule lives in :mod:`qann_pipeline.sweeps.tuning`."""

from __future__ import annotations

import logging

from hydra_plugins.hydra_optuna_sweeper.optuna_sweeper import OptunaSweeper
from qann_pipeline.sweeps.tuning import tolerate_failed_trials, warm_start_params

log = logging.getLogger(__name__)


class WarmStartOptunaSweeper(OptunaSweeper):
    """hydra-optuna-sweeper's sweeper, its study seeded with one enqueued trial: ``sweep.warm_start``."""

    def sweep(self, arguments: list) -> None:
        import optuna

        params = warm_start_params(self.sweeper.config)
        real = optuna.create_study

        def create_study(*args, **kwargs):
            study = real(*args, **kwargs)
            tolerate_failed_trials(study)  # a failed trial does not end the sweep
            if params and not study.trials:
                study.enqueue_trial(dict(params))
                log.info(f"Warm start: trial 0 runs the defaults {params}")
            return study

        optuna.create_study = create_study
        try:
            return super().sweep(arguments)
        finally:
            optuna.create_study = real
