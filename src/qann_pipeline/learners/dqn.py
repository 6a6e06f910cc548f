"""The DQN baseline: stable-baselines3's ``DQN("MlpPolicy")`` on the same environment.

It trains on the one training env (:func:`.learners.sb3_env.training_env`: the vector env of
``gymnasium.make_vec("qann/PioneerNav-v0")`` on the rollout engine, through SB3's ``VecEnv``
API). Same worlds, same tasks, same 4 motion actions, same stop rule (the env ends the episode at
the goal), same reward (eq. 4-5 with the configured terms); the observation is the continuous 10-d
one, scaled to [0, 1] as the Q-ANN sees it. The checkpoint kept is chosen by evaluations on the
rollout engine (all validation tasks at once) through :class:`DQNController`, the forward pass the
evaluation itself runs. Hyperparameters live in ``conf/dqn/default.yaml``
under SB3's own names, as rl-baselines3-zoo keeps them.

The model is saved as SB3's zip with a ``qann_meta.json`` inside (input scaling, network shape).
For evaluation we never unpickle it: :func:`load_policy` reads only the zip's ``policy.pth`` (a
torch state_dict, ``weights_only=True``) into a Q-network built from that JSON.
"""

from __future__ import annotations

import io
import json
import math
import pickle
import re
import time
import zipfile
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces

from ..core.config import require
from ..core.errors import MissingInputError, QannError
from ..core.reproducible import deterministic_torch
from ..core.safezip import (
    UNPICKLE_ERRORS,
    ZIP_ERRORS,
    ZipLimits,
    check_torch_zip,
    open_model_zip,
    read_member,
    reason,
    short,
)
from ..core.seeds import int_seed
from ..core.selection import BestKeeper
from ..envs.config import N_MOTION_ACTIONS
from ..envs.observation import N_OBS, obs_bounds, scale
from ..worlds import task_cycle
from .controllers import BatchPolicy, Controller


def _zoo_hyperparams() -> dict[str, Any]:
    """conf/dqn/default.yaml's hyperparams (rl-baselines3-zoo's LunarLander entry; a test checks
    that the two agree)."""
    return {"learning_rate": 0.00063, "buffer_size": 50000, "learning_starts": 1000, "batch_size": 128,
            "gamma": 0.99, "train_freq": 4, "gradient_steps": 1, "target_update_interval": 250,
            "exploration_fraction": 0.12, "exploration_initial_eps": 1.0, "exploration_final_eps": 0.05,
            "policy_kwargs": {"net_arch": [64, 64]}}


@dataclass(frozen=True)
class DQNConfig:
    total_timesteps: int = 50_000  # env steps of training per seed (see conf/dqn/default.yaml)
    max_steps: int = 500  # per training episode (time-outs bootstrap: SB3 handles truncation)
    eval_freq: int = 5_000  # env steps between the validation evaluations
    eval_tasks: int = 100  # validation tasks each evaluation runs (worlds interleaved); the best is kept
    n_envs: int = 1  # sub-envs of the training vector env (SB3 counts total_timesteps over all of them)
    hyperparams: dict[str, Any] = field(default_factory=_zoo_hyperparams)  # SB3's DQN(...) keyword arguments

    def check(self, prefix: str) -> None:
        require(self.total_timesteps >= 1, f"{prefix}.total_timesteps", "must be >= 1")
        require(self.max_steps >= 1, f"{prefix}.max_steps", "must be >= 1")
        require(self.eval_freq >= 1, f"{prefix}.eval_freq", "must be >= 1")
        require(self.eval_tasks >= 1, f"{prefix}.eval_tasks", "must be >= 1")
        require(1 <= self.n_envs <= 256, f"{prefix}.n_envs", f"must be in [1, 256], got {self.n_envs}")
        allowed = {"learning_rate", "buffer_size", "learning_starts", "batch_size", "tau", "gamma", "train_freq",
                   "gradient_steps", "target_update_interval", "exploration_fraction", "exploration_initial_eps",
                   "exploration_final_eps", "max_grad_norm", "policy_kwargs"}
        for k in self.hyperparams:
            require(k in allowed, f"{prefix}.hyperparams.{k}", f"not a DQN hyperparameter we pass (allowed: {sorted(allowed)})")
        pk = self.hyperparams.get("policy_kwargs", {}) or {}
        require(set(pk) <= {"net_arch"}, f"{prefix}.hyperparams.policy_kwargs", "only net_arch is supported")
        arch, key = pk.get("net_arch", [64, 64]), f"{prefix}.hyperparams.policy_kwargs.net_arch"
        # what load_policy accepts, so that no config trains a file the loader then refuses
        require(isinstance(arch, (list, tuple)) and 1 <= len(arch) <= MAX_LAYERS
                and all(type(u) is int and 1 <= u <= MAX_WIDTH for u in arch), key,
                f"must be 1 to {MAX_LAYERS} integers in [1, {MAX_WIDTH}], got {str(arch)[:60]}")
        require(n_params(list(arch)) <= MAX_PARAMS, key,
                f"{n_params(list(arch)):,} parameters, over the limit of {MAX_PARAMS:,}")


def net_arch(cfg: DQNConfig) -> list[int]:
    return list((cfg.hyperparams.get("policy_kwargs") or {}).get("net_arch", [64, 64]))


def train_dqn(worlds, env_cfg, reward_cfg, cfg: DQNConfig, progress: bool = False, validation=None, seed: int = 0,
              label: str | None = None):
    """Train SB3's DQN; every ``cfg.eval_freq`` steps the greedy policy runs on (at most
    ``cfg.eval_tasks`` of) the ``validation`` worlds' tasks (the training worlds' when None), all
    at once on the batched rollout engine, through :class:`DQNController` (the float64 forward
    pass the evaluation uses); the policy of the best success rate (ties: the later) is the one
    kept. ``progress``: SB3's bar; ``label``: a line per evaluation instead (:meth:`EngineValidation.line`,
    for a seed trained in a worker process). Returns the model (the kept weights in its policy), the
    evaluation curve, the kept step and the wall time."""
    import copy

    from stable_baselines3 import DQN
    from stable_baselines3.common.callbacks import BaseCallback

    from .sb3_env import training_env

    deterministic_torch()
    ecfg = replace(env_cfg, max_steps=cfg.max_steps)
    low, high = obs_bounds(env_cfg.sonar, worlds)
    env = training_env(worlds, ecfg, reward_cfg, cfg.n_envs, low, high)
    evals = EngineValidation.build(validation or worlds, ecfg, reward_cfg, cfg.eval_tasks, seed, "dqn.eval_noise")
    every = max(1, cfg.eval_freq // cfg.n_envs)  # callback calls are vector steps of n_envs env steps
    hp = dict(cfg.hyperparams)
    hp["policy_kwargs"] = {"net_arch": net_arch(cfg), "optimizer_kwargs": {"foreach": True}}
    model = DQN("MlpPolicy", env, device="cpu", seed=int_seed(seed, "dqn.train"), verbose=0, **hp)
    _lean_policy_calls(model.policy)
    undo = _lean_training(model)
    # the best validation evaluation (ties: the later); with no evaluation, the final weights
    kept = BestKeeper(ties="later", score=-1.0, step=cfg.total_timesteps, value=None)
    curve: list[dict] = []

    class EngineEval(BaseCallback):
        """EvalCallback's schedule (every eval_freq calls) and figures, on the engine."""

        def _on_step(self) -> bool:
            if self.n_calls % every:
                return True
            ctl = DQNController(self.model.policy, env_cfg.goal_radius, low, high)
            row = evals.evaluate(ctl, len(curve), int(self.num_timesteps))
            curve.append(row)
            kept.offer(int(self.num_timesteps), row["success_rate"],
                       lambda: copy.deepcopy(self.model.policy.state_dict()))
            evals.line(label, row, cfg.total_timesteps, start)
            return True

    start = time.perf_counter()
    try:
        model.learn(total_timesteps=cfg.total_timesteps, callback=EngineEval(), progress_bar=progress)
    finally:
        undo()
    wall = time.perf_counter() - start
    if kept.value is not None:
        model.policy.load_state_dict(kept.value)
    return model, curve, kept.step, wall


@dataclass(frozen=True)
class EngineValidation:
    """The validation evaluations of an SB3 learner (:func:`train_dqn`, and the further baselines
    of :mod:`.baselines`): the tasks, the engine that runs them all at once, and whether its sonar
    is noisy (then each evaluation draws its own episode seeds from ``stream``)."""

    engine: Any
    tasks: list
    noisy: bool
    seed: int
    stream: str

    @classmethod
    def build(cls, selection, ecfg, reward_cfg, n_tasks: int, seed: int, stream: str) -> EngineValidation:
        """At most ``n_tasks`` tasks of the ``selection`` worlds (interleaved) on one engine."""
        from ..envs.engine import RolloutEngine

        eval_tasks = task_cycle(selection)[:n_tasks]
        engine = RolloutEngine(selection, ecfg, reward_cfg, n_slots=len(eval_tasks))
        s = ecfg.sonar
        noisy = s.noise_std > 0 or s.dropout > 0
        return cls(engine, eval_tasks, noisy, seed, stream)

    def evaluate(self, controller: Controller, index: int, timestep: int) -> dict:
        """The ``index``-th evaluation, at ``timestep``, of the greedy ``controller``: its row of
        the evaluation curve."""
        from .controllers import run_episodes

        seeds = [int_seed(self.seed, self.stream, index, w, t) if self.noisy else None for w, t in self.tasks]
        res = run_episodes(self.engine, controller, [(w, t, sd) for (w, t), sd in zip(self.tasks, seeds)])
        rate = float(np.mean([r.success for r in res]))
        return {"timestep": timestep, "mean_reward": float(np.mean([r.reward for r in res])),
                "mean_length": float(np.mean([r.steps for r in res])), "success_rate": rate}

    def line(self, label: str | None, row: dict, total: int, start: float) -> None:
        """A progress line for the evaluation ``row`` (none when ``label`` is None): the steps
        done of ``total``, the validation success and the seconds since ``start``."""
        if label is None:
            return
        from ..core.progress import progress_line

        progress_line(f"{label}: {row['timestep']:,}/{total:,} steps, validation success "
                      f"{row['success_rate']:.2f} on {len(self.tasks)} tasks, {time.perf_counter() - start:.0f} s")


def _lean_policy_calls(policy) -> None:
    """SB3's per-step overhead, trimmed without changing a number: ``predict`` (one call per env
    step) goes straight to the Q-network with the same torch operations (float32 input, the
    ``Flatten`` extractor a no-op on ``[n, 10]``, the layers as :func:`_lean_forward` calls them,
    the argmax), and ``set_training_mode`` skips the walk over every module when the mode is
    already set (SB3 sets it on every ``predict`` and every ``train``) and otherwise sets the
    same ``training`` flags that ``Module.train`` would. Instance attributes only: the saved zip
    names SB3's own ``DQNPolicy``."""
    import torch as th
    from torch import nn

    q_net = policy.q_net
    forward = _lean_forward(q_net) or q_net.q_net
    mode = {"training": None}
    full_set = policy.set_training_mode
    modules = list(q_net.modules())  # what q_net.train(mode) walks (QNetwork.set_training_mode)
    plain = all(type(m).train is nn.Module.train for m in modules)

    def set_training_mode(training: bool) -> None:
        if mode["training"] is not training:
            if plain and type(training) is bool:
                for m in modules:  # the plain attribute Module.__setattr__ ends up setting
                    object.__setattr__(m, "training", training)
                object.__setattr__(policy, "training", training)
            else:
                full_set(training)
            mode["training"] = training

    def predict(observation, state=None, episode_start=None, deterministic=False):
        set_training_mode(False)
        obs = np.asarray(observation)
        if obs.ndim != 2 or obs.shape[1] != N_OBS:
            raise ValueError(f"the DQN expects observations [n, {N_OBS}], got shape {obs.shape}")
        x = th.from_numpy(obs) if obs.dtype == np.float32 else th.as_tensor(obs, dtype=th.float32)  # (as_tensor's)
        with th.no_grad():
            actions = forward(x).argmax(dim=1).reshape(-1)
        return actions.numpy(), state

    policy.set_training_mode = set_training_mode
    policy.predict = predict


def _lean_forward(q_network):
    """``QNetwork.forward`` without ``Module.__call__`` (its hook dispatch is most of the cost of
    a forward pass this small): the ``Sequential``'s ``Linear`` and ``ReLU`` layers as the
    functions their ``forward`` calls (``F.linear``, ``torch.relu``) on the same parameter
    tensors (updated in place by the optimizer, the target update and ``load_state_dict``), so
    the same autograd graph and the same numbers. The ``FlattenExtractor`` and ``preprocess_obs``
    are no-ops on the float32 ``[n, N_OBS]`` batches it is given. None for any other network
    (or one with hooks): the caller then keeps SB3's own path."""
    import torch as th
    from stable_baselines3.common.torch_layers import FlattenExtractor
    from torch import nn
    from torch.nn import functional as F

    space = q_network.observation_space
    if (type(q_network.features_extractor) is not FlattenExtractor or not isinstance(space, spaces.Box)
            or space.shape != (N_OBS,) or space.dtype != np.float32):
        return None
    layers = []
    for m in q_network.modules():
        if m._forward_hooks or m._forward_pre_hooks or m._backward_hooks:
            return None
    for m in q_network.q_net:
        if type(m) is nn.Linear:
            layers.append((m.weight, m.bias))
        elif type(m) is nn.ReLU and not m.inplace:
            layers.append(None)
        else:
            return None
    linear, relu = F.linear, th.relu

    def forward(x):
        for layer in layers:
            x = relu(x) if layer is None else linear(x, layer[0], layer[1])
        return x

    return forward


def _lean_adam(optimizer):
    """``optimizer.step()`` for the one Adam SB3's DQN trains here (one parameter group,
    ``foreach=True``; not fused, capturable, amsgrad, maximize or differentiable; no weight decay;
    float32 CPU parameters): the foreach operations of torch's ``_multi_tensor_adam`` on the same
    state tensors, with the same Python-float bias corrections, in the same order, without the
    wrapper, hook, grouping and checking around them (most of a step's cost for 6 small tensors).
    The first step (the state's lazy initialisation), a step with hooks registered or with a
    setting changed since runs torch's own ``step``. None for any other optimizer."""
    import torch as th
    from torch.optim import Adam
    from torch.optim import optimizer as torch_optimizer

    if type(optimizer) is not Adam or len(optimizer.param_groups) != 1:
        return None
    group = optimizer.param_groups[0]

    def plain() -> bool:
        return (len(optimizer.param_groups) == 1 and optimizer.param_groups[0] is group
                and group.get("foreach") is True and not group.get("fused") and not group.get("capturable")
                and not group.get("amsgrad") and group.get("weight_decay") == 0 and not group.get("maximize")
                and not group.get("differentiable") and not group.get("decoupled_weight_decay")
                and not optimizer.defaults.get("differentiable")
                and all(type(v) is float for v in (group["lr"], group["eps"], *group["betas"]))
                and "step" not in optimizer.__dict__  # (a wrapper put on this optimizer's step, as LR schedulers do)
                and not (optimizer._optimizer_step_pre_hooks or optimizer._optimizer_step_post_hooks
                         or torch_optimizer._global_optimizer_pre_hooks
                         or torch_optimizer._global_optimizer_post_hooks))

    if not plain() or not all(p.device.type == "cpu" and p.dtype == th.float32 for p in group["params"]):
        return None
    one = th.tensor(1.0, device="cpu")  # the step increment torch wraps anew on every step (never written to)

    def step() -> None:
        if not plain():
            return optimizer.step()
        tensors = _adam_tensors(optimizer, group)
        if tensors is None:
            return optimizer.step()
        _multi_tensor_adam(tensors, group, one)

    return step


@dataclass(frozen=True)
class _AdamTensors:
    """The tensors of one Adam step, in the order of the group's parameters that have a grad."""

    params: list
    grads: list
    exp_avgs: list
    exp_avg_sqs: list
    state_steps: list


def _adam_tensors(optimizer, group) -> _AdamTensors | None:
    """``Adam._init_group`` for :func:`_lean_adam`'s step: the parameters with a grad and their
    state, or None where torch's own ``step`` must run (the lazy state initialisation, or
    anything unusual)."""
    import torch as th

    params, grads, exp_avgs, exp_avg_sqs, state_steps = [], [], [], [], []
    for p in group["params"]:  # Adam._init_group
        if p.grad is not None:
            state = optimizer.state.get(p)
            if not state or p.grad.is_sparse or p.device.type != "cpu" or p.dtype != th.float32:
                return None  # the lazy state initialisation (or anything unusual): torch's own
            params.append(p)
            grads.append(p.grad)
            exp_avgs.append(state["exp_avg"])
            exp_avg_sqs.append(state["exp_avg_sq"])
            state_steps.append(state["step"])
    if not params or not all(s.is_cpu and s.dtype == th.float32 and s.dim() == 0 for s in state_steps):
        return None
    return _AdamTensors(params, grads, exp_avgs, exp_avg_sqs, state_steps)


def _multi_tensor_adam(tensors: _AdamTensors, group, one) -> None:
    """torch's ``_multi_tensor_adam`` (capturable=False, amsgrad=False, weight_decay=0,
    maximize=False) on ``tensors``, with the group's betas, lr and eps: the same foreach operations and
    Python-float bias corrections, in the same order, with grad disabled as the step does."""
    import torch as th

    params, grads, exp_avgs, exp_avg_sqs = tensors.params, tensors.grads, tensors.exp_avgs, tensors.exp_avg_sqs
    state_steps = tensors.state_steps
    beta1, beta2 = group["betas"]
    lr, eps = group["lr"], group["eps"]
    prev = th.is_grad_enabled()
    th.set_grad_enabled(False)  # the step's _use_grad_for_differentiable
    try:  # _multi_tensor_adam: capturable=False, amsgrad=False, weight_decay=0, maximize=False
        th._foreach_add_(state_steps, one, alpha=1.0)
        th._foreach_lerp_(exp_avgs, grads, 1 - beta1)
        th._foreach_mul_(exp_avg_sqs, beta2)
        th._foreach_addcmul_(exp_avg_sqs, grads, grads, 1 - beta2)
        steps = [s.item() for s in state_steps]  # (torch reads each twice: the same float)
        bias_correction1 = [1 - beta1**t for t in steps]
        bias_correction2 = [1 - beta2**t for t in steps]
        step_size = [(lr / bc) * -1 for bc in bias_correction1]
        bias_correction2_sqrt = [bc**0.5 for bc in bias_correction2]
        exp_avg_sq_sqrt = th._foreach_sqrt(exp_avg_sqs)
        th._foreach_div_(exp_avg_sq_sqrt, bias_correction2_sqrt)
        th._foreach_add_(exp_avg_sq_sqrt, eps)
        th._foreach_addcdiv_(params, exp_avgs, exp_avg_sq_sqrt, step_size)
    finally:
        th.set_grad_enabled(prev)


def _lean_training(model):
    """SB3's ``DQN.train`` and ``OffPolicyAlgorithm.collect_rollouts`` (SB3 2.x), as instance
    methods of ``model`` that do the same operations in the same order with less Python around
    them: the same global-RNG draws (``np.random.rand`` for epsilon, ``randint`` for the replay
    indices and the env indices, the action space's own generator for random actions), the same
    replay buffer contents, the same torch operations on the same tensors (the replay batch as
    tensors over the freshly indexed arrays rather than copies of them, the layers called as
    :func:`_lean_forward` does, ``clip_grad_norm_``'s foreach norm and scaling written out, the
    ``zero_grad(set_to_none=True)`` as setting the grads to None, Adam's step as
    :func:`_lean_adam` does it). tests/test_dqn_lean.py trains both ways and compares the
    weights, the optimizer state, the buffer, the counters and the RNG states. What is
    left out only fed SB3's logger (the loss's ``.item()``, ``logger.record``, ``dump_logs``), and
    only while that logger writes nowhere (``verbose=0``, no tensorboard); otherwise, or for a
    setup this does not cover (another buffer, VecNormalize, action noise, episodic train_freq,
    another network), SB3's own methods run. Returns the function that removes the instance
    methods again, so that ``model.save`` sees SB3's attributes only."""
    policy = model.policy
    online, target = _lean_forward(policy.q_net), _lean_forward(policy.q_net_target)
    if (online is None or target is None or model.action_noise is not None or model.use_sde
            or not isinstance(model.action_space, spaces.Discrete) or model.optimize_memory_usage):
        return lambda: None
    # (each captures SB3's own method, for the setups it does not cover, before it is replaced)
    train = _lean_train(model, online, target)
    collect_rollouts = _lean_collect_rollouts(model)
    model.train = train
    model.collect_rollouts = collect_rollouts

    def undo() -> None:
        model.__dict__.pop("train", None)
        model.__dict__.pop("collect_rollouts", None)

    return undo


def _logging(model) -> bool:
    """Does SB3's logger write anywhere (then its own methods run)."""
    return bool(model.logger.output_formats)


def _lean_train(model, online, target):
    """The lean ``DQN.train`` of :func:`_lean_training`, for ``model`` whose Q-networks
    :func:`_lean_forward` gave ``online`` and ``target``: a closure over SB3's own ``train``
    (which runs where the logger writes or the buffer is another), the policy's parameters and
    the lean step of its optimizer (made again when SB3 replaces the optimizer)."""
    from stable_baselines3.common.buffers import ReplayBuffer

    policy = model.policy
    sb3_train = model.train
    params = list(policy.parameters())  # what clip_grad_norm_ walks (q_net's, then q_net_target's), fixed objects
    adam = {"optimizer": None, "step": None}  # policy.optimizer's step, lean where _lean_adam can

    def train(gradient_steps: int, batch_size: int = 100) -> None:
        rb = model.replay_buffer
        if _logging(model) or type(rb) is not ReplayBuffer or rb.optimize_memory_usage or model._vec_normalize_env is not None:
            return sb3_train(gradient_steps, batch_size=batch_size)
        policy.set_training_mode(True)
        optimizer = policy.optimizer
        if optimizer is not adam["optimizer"]:
            adam.update(optimizer=optimizer, step=_lean_adam(optimizer) or optimizer.step)
        adam_step = adam["step"]
        lr = model.lr_schedule(model._current_progress_remaining)  # _update_learning_rate
        for group in optimizer.param_groups:
            group["lr"] = lr
        gamma, max_norm = model.gamma, float(model.max_grad_norm)
        for _ in range(gradient_steps):
            loss = _td_loss(online, target, _replay_sample(rb, batch_size), gamma)
            for group in optimizer.param_groups:  # optimizer.zero_grad() (set_to_none)
                for p in group["params"]:
                    p.grad = None
            loss.backward()
            _clip_grad_norm(params, max_norm)
            adam_step()
        model._n_updates += gradient_steps

    return train


@dataclass(frozen=True)
class _ReplayBatch:
    """A replay batch as ``ReplayBufferSamples`` holds it: tensors over the indexed rows."""

    observations: Any
    actions: Any
    next_observations: Any
    dones: Any
    rewards: Any


def _replay_sample(rb, batch_size: int) -> _ReplayBatch:
    """``ReplayBuffer.sample`` / ``_get_samples``: the same global-RNG draws (the rows, then
    the envs) and the same rows, as tensors over the freshly indexed arrays."""
    import torch as th

    upper_bound = rb.buffer_size if rb.full else rb.pos
    batch_inds = np.random.randint(0, upper_bound, size=batch_size)
    if rb.n_envs == 1:
        # randint(0, high=1) is all zeros and leaves the legacy global RNG's state as it
        # is (NumPy draws nothing for a range of one value), so it is not called; the
        # rows are the same ones indexed through env 0
        next_obs = th.from_numpy(rb.next_observations[:, 0][batch_inds])
        obs = th.from_numpy(rb.observations[:, 0][batch_inds])
        actions = th.from_numpy(rb.actions[:, 0][batch_inds])
        dones = th.from_numpy((rb.dones[:, 0][batch_inds] * (1 - rb.timeouts[:, 0][batch_inds])).reshape(-1, 1))
        rewards = th.from_numpy(rb.rewards[:, 0][batch_inds].reshape(-1, 1))
    else:
        env_indices = np.random.randint(0, high=rb.n_envs, size=(len(batch_inds),))
        next_obs = th.from_numpy(rb.next_observations[batch_inds, env_indices, :])
        obs = th.from_numpy(rb.observations[batch_inds, env_indices, :])
        actions = th.from_numpy(rb.actions[batch_inds, env_indices, :])
        dones = th.from_numpy((rb.dones[batch_inds, env_indices]
                               * (1 - rb.timeouts[batch_inds, env_indices])).reshape(-1, 1))
        rewards = th.from_numpy(rb.rewards[batch_inds, env_indices].reshape(-1, 1))
    return _ReplayBatch(obs, actions, next_obs, dones, rewards)


def _td_loss(online, target, batch: _ReplayBatch, gamma: float):
    """``DQN.train``'s loss on ``batch``: the 1-step TD target from the target network (no
    grad), the online Q-values of the actions taken, their smooth L1 (Huber) loss."""
    import torch as th
    from torch.nn import functional as F

    with th.no_grad():
        next_q_values = target(batch.next_observations)
        next_q_values, _ = next_q_values.max(dim=1)
        next_q_values = next_q_values.reshape(-1, 1)
        target_q_values = batch.rewards + (1 - batch.dones) * gamma * next_q_values
    current_q_values = online(batch.observations)
    current_q_values = th.gather(current_q_values, dim=1, index=batch.actions.long())
    return F.smooth_l1_loss(current_q_values, target_q_values)


def _clip_grad_norm(params: list, max_norm: float) -> None:
    """``clip_grad_norm_(params, max_norm)`` as torch runs it on CPU (foreach): the total
    2-norm of the grads, and every grad scaled by ``min(1, max_norm / (norm + 1e-6))``."""
    import torch as th

    with th.no_grad():
        grads = [p.grad for p in params if p.grad is not None]
        if grads:
            norms = th._foreach_norm(grads, 2.0)
            total_norm = th.linalg.vector_norm(th.stack(norms), 2.0)
            clip_coef = max_norm / (total_norm + 1e-6)
            th._foreach_mul_(grads, th.clamp(clip_coef, max=1.0))


def _lean_collect_rollouts(model):
    """The lean ``OffPolicyAlgorithm.collect_rollouts`` of :func:`_lean_training`: a closure
    over SB3's own (which runs for the setups it does not cover), the policy and the action
    space. Each vector step as SB3 takes it: the action, the env step, the callback (given the
    loop's locals, as SB3 does), the info buffers, the transition stored, ``DQN._on_step``."""
    from stable_baselines3.common.buffers import ReplayBuffer
    from stable_baselines3.common.type_aliases import RolloutReturn, TrainFrequencyUnit

    policy = model.policy
    sb3_collect = model.collect_rollouts
    action_space = model.action_space

    def collect_rollouts(env, callback, train_freq, replay_buffer, action_noise=None, learning_starts=0,
                         log_interval=None):
        rb = replay_buffer
        if (_logging(model) or action_noise is not None or train_freq.unit != TrainFrequencyUnit.STEP
                or type(rb) is not ReplayBuffer or rb.optimize_memory_usage or model._vec_normalize_env is not None
                or not isinstance(rb.observation_space, spaces.Box)):
            return sb3_collect(env, callback, train_freq, replay_buffer, action_noise=action_noise,
                               learning_starts=learning_starts, log_interval=log_interval)
        policy.set_training_mode(False)
        num_collected_steps, num_collected_episodes = 0, 0
        n_envs = env.num_envs
        every = max(model.target_update_interval // model.n_envs, 1)
        callback.on_rollout_start()
        continue_training = True
        while num_collected_steps < train_freq.frequency:
            actions = _sample_actions(model, policy, action_space, n_envs, learning_starts)
            buffer_actions = actions
            new_obs, rewards, dones, infos = env.step(actions)
            model.num_timesteps += n_envs
            num_collected_steps += 1
            callback.update_locals(locals())
            if not callback.on_step():
                return RolloutReturn(num_collected_steps * n_envs, num_collected_episodes, continue_training=False)
            ended = dones.tolist()
            _update_info_buffer(model, infos, ended)
            _store_transition(model, rb, buffer_actions, new_obs, rewards, dones, infos, ended)
            model._current_progress_remaining = 1.0 - float(model.num_timesteps) / float(model._total_timesteps)
            _dqn_on_step(model, every)
            for done in ended:
                if done:
                    num_collected_episodes += 1
                    model._episode_num += 1  # (dump_logs only feeds the logger)
        callback.on_rollout_end()
        return RolloutReturn(num_collected_steps * n_envs, num_collected_episodes, continue_training)

    return collect_rollouts


def _sample_actions(model, policy, action_space, n_envs: int, learning_starts: int) -> np.ndarray:
    """``_sample_action`` and ``DQN.predict`` (not deterministic) for a vectorized observation:
    random before ``learning_starts``, then epsilon-greedy (the same global-RNG and action-space
    draws)."""
    if model.num_timesteps < learning_starts:
        return np.array([action_space.sample() for _ in range(n_envs)])
    if np.random.rand() < model.exploration_rate:
        return np.array([action_space.sample() for _ in range(model._last_obs.shape[0])])
    actions, _ = policy.predict(model._last_obs, None, None, False)
    return actions


def _update_info_buffer(model, infos, ended: list) -> None:
    """``_update_info_buffer``: the episodes' Monitor infos and the successes of those that ended."""
    for idx, info in enumerate(infos):
        maybe_ep_info = info.get("episode")
        maybe_is_success = info.get("is_success")
        if maybe_ep_info is not None:
            model.ep_info_buffer.extend([maybe_ep_info])
        if maybe_is_success is not None and ended[idx]:
            model.ep_success_buffer.append(maybe_is_success)


def _store_transition(model, rb, buffer_actions, new_obs, rewards, dones, infos, ended: list) -> None:
    """``_store_transition`` and ``ReplayBuffer.add``: the same rows written into the buffer (an
    ended episode's next observation is its terminal one), then the new last observation."""
    model._last_original_obs = model._last_obs
    pos = rb.pos
    rb.observations[pos] = model._last_original_obs
    next_obs = rb.next_observations[pos]
    next_obs[...] = new_obs
    for i, done in enumerate(ended):
        if done and infos[i].get("terminal_observation") is not None:
            next_obs[i] = infos[i]["terminal_observation"]
    rb.actions[pos] = buffer_actions.reshape((rb.n_envs, rb.action_dim))
    rb.rewards[pos] = rewards
    rb.dones[pos] = dones
    if rb.handle_timeout_termination:
        rb.timeouts[pos] = np.array([info.get("TimeLimit.truncated", False) for info in infos])
    rb.pos += 1
    if rb.pos == rb.buffer_size:
        rb.full = True
        rb.pos = 0
    model._last_obs = new_obs


def _dqn_on_step(model, every: int) -> None:
    """``DQN._on_step``: the target network's update every ``every`` calls, the exploration rate."""
    from stable_baselines3.common.utils import polyak_update

    model._n_calls += 1
    if model._n_calls % every == 0:
        polyak_update(model.q_net.parameters(), model.q_net_target.parameters(), model.tau)
        polyak_update(model.batch_norm_stats, model.batch_norm_stats_target, 1.0)
    model.exploration_rate = model.exploration_schedule(model._current_progress_remaining)


META_NAME = "qann_meta.json"
META_FORMAT = "qann-dqn/1"


# SB3 stores these for resuming training; they hold wall-clock times (the Monitor's episode
# times, the start time), so they are left out of the saved zip: the same training gives the
# same bytes. DQN.load still reads the zip (a later .learn() starts them afresh).
TIME_DEPENDENT = ("ep_info_buffer", "ep_success_buffer", "start_time")
ZIP_DATE = (1980, 1, 1, 0, 0, 0)
ADDRESS = re.compile(rb" at 0x[0-9a-f]+")
HOST_OS = re.compile(rb"^- OS: .*$", re.MULTILINE)  # system_info.txt's kernel build: differs from host to host


def save_dqn(model, path: str | Path, input_low, input_high, arch: list[int]) -> None:
    """SB3's zip, plus ``qann_meta.json`` inside it: the input scaling and the network shape, so
    that :func:`load_policy` rebuilds the Q-network without unpickling anything. Written with
    fixed member timestamps and without SB3's wall-clock fields, so it is reproducible."""
    from ..core.io import atomic_write_bytes

    raw = io.BytesIO()
    model.save(raw, exclude=list(TIME_DEPENDENT))
    out = io.BytesIO()
    with zipfile.ZipFile(io.BytesIO(raw.getvalue())) as src, zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as dst:
        # SB3's ``data`` JSON also holds human-readable reprs of the policy class's functions,
        # with their memory addresses ("<function ... at 0x7f...>"): informational only (loading
        # reads the ":serialized:" entries), and dropped so that the bytes do not vary.
        # And system_info.txt names the host's kernel build (the rest, the library versions, stays).
        clean = {"data": lambda b: ADDRESS.sub(b"", b), "system_info.txt": lambda b: HOST_OS.sub(b"- OS: Linux", b)}
        members = [(i.filename, clean.get(i.filename, lambda b: b)(src.read(i))) for i in src.infolist()]
        members.append((META_NAME, json.dumps({"format": META_FORMAT, "input_low": list(map(float, input_low)),
                                               "input_high": list(map(float, input_high)),
                                               "net_arch": list(arch)}).encode()))
        for name, data in members:
            dst.writestr(zipfile.ZipInfo(name, date_time=ZIP_DATE), data, compress_type=zipfile.ZIP_DEFLATED)
    atomic_write_bytes(path, out.getvalue())


class DQNFileError(QannError, ValueError):
    """A DQN zip is truncated, altered or does not match the configured network."""


MAX_LAYERS = 8  # hidden layers a DQN file's net_arch may declare
MAX_WIDTH = 4096  # units per hidden layer
MAX_PARAMS = 2_000_000  # weights and biases of one Q-network (the project's [64, 64]: 5,060)
MAX_META = 1 << 16  # [bytes] qann_meta.json (the project's: about 200)
PTH_OVERHEAD = 1 << 16  # [bytes] a torch file's pickle, record headers and alignment beside its tensors


def n_params(arch: list[int]) -> int:
    """Weights and biases of the 10-...-4 Q-network of hidden sizes ``arch``."""
    dims = [N_OBS, *arch, N_MOTION_ACTIONS]
    return sum(i * o + o for i, o in zip(dims, dims[1:]))


def policy_bytes(params: int) -> int:
    """[bytes] The most a ``policy.pth`` of two such networks (q_net, q_net_target) may hold: 8
    bytes a parameter (float64; SB3 saves float32) plus :data:`PTH_OVERHEAD`."""
    return 2 * params * 8 + PTH_OVERHEAD


# The zip: SB3's 6 members and ours; policy.optimizer.pth (Adam's two moments of q_net) is as large as
# policy.pth, and the rest (SB3's ``data`` JSON, versions) a few KB. Every member is checked against
# the largest architecture allowed; policy.pth then against the one qann_meta.json declares.
DQN_LIMITS = ZipLimits(members=64, member=policy_bytes(MAX_PARAMS), total=4 * policy_bytes(MAX_PARAMS) + (1 << 20),
                       why=f" (the largest net_arch a DQN file may declare: {MAX_PARAMS:,} parameters)")
# policy.pth, itself torch's zip: 2 networks x 2 tensors a layer, plus 6 records
POLICY_MEMBERS = 2 * 2 * (MAX_LAYERS + 1) + 6


def load_policy(path: str | Path):
    """The trained Q-network and its input bounds from the zip, reading only ``qann_meta.json``
    and ``policy.pth`` (a torch state_dict, ``weights_only=True``); SB3's ``DQN.load`` would
    unpickle the zip's ``data``. Each is read only once its declared size is within bounds: the
    zip's directory and members within :data:`DQN_LIMITS`, the JSON (checked field by field) at
    most :data:`MAX_META` bytes, ``policy.pth`` at most the size of the architecture it declares;
    its tensors' shapes are checked against that architecture before the policy is built. Any
    problem is a :class:`DQNFileError` naming the file and the field or limit."""
    path = Path(path)
    if not path.is_file():
        raise MissingInputError(path, "no such DQN model file")
    where = str(path)
    try:
        with open_model_zip(path, where, DQN_LIMITS, DQNFileError) as zf:
            arch, low, high = _read_meta(path, read_member(zf, META_NAME, MAX_META, where, DQNFileError))
            params = n_params(arch)
            limit = policy_bytes(params)
            blob = read_member(zf, "policy.pth", limit, where, DQNFileError,
                               f" for net_arch {arch} (2 x {params:,} parameters x 8 bytes + {PTH_OVERHEAD:,})")
        state = _read_state(path, blob, limit)
    except KeyError as exc:  # a member is missing
        raise DQNFileError(f"{path}: not a DQN zip saved by this project ({str(exc.args[0])[:100]})") from None
    except ZIP_ERRORS as exc:
        raise DQNFileError(f"{path}: unreadable DQN model file, truncated or altered ({reason(exc)})") from None
    _check_state(path, state, arch)
    return LoadedPolicy(arch, state), low, high


class LoadedPolicy:
    """What :func:`load_policy` returns: the trained ``q_net`` as SB3's ``DQNPolicy`` holds it
    (a module whose ``q_net`` is the ``nn.Sequential`` of Linear layers and ReLUs, the
    ``Flatten`` extractor a no-op on ``[n, 10]``), built with torch alone: building SB3's policy
    would import SB3 and make an optimizer (torch imports its compiler for that, seconds in each
    evaluation process) only to be discarded. ``q_net_target`` is checked but not kept."""

    def __init__(self, arch: list[int], state: dict):
        import torch

        dims = [N_OBS, *arch, N_MOTION_ACTIONS]
        layers: list = []
        for k, (n_in, n_out) in enumerate(zip(dims, dims[1:])):
            layers.append(torch.nn.Linear(n_in, n_out))
            if k < len(dims) - 2:
                layers.append(torch.nn.ReLU())

        class QNetwork(torch.nn.Module):
            def __init__(self):
                super().__init__()
                self.q_net = torch.nn.Sequential(*layers)

            def forward(self, obs):
                return self.q_net(obs.float())

        self.q_net = QNetwork()
        self.q_net.load_state_dict({k[len("q_net."):]: v for k, v in state.items() if k.startswith("q_net.")})
        self.q_net.eval()


def _no_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """``json.loads``'s object hook: a key given twice is an error (json would keep the last)."""
    out = {}
    for k, v in pairs:
        if k in out:
            raise ValueError(f"duplicate key {short(k)}")
        out[k] = v
    return out


def _read_meta(path: Path, raw: bytes) -> tuple[list[int], list[float], list[float]]:
    """(net_arch, input_low, input_high) of ``qann_meta.json``, every field checked: its format,
    1 to :data:`MAX_WIDTH` units in at most :data:`MAX_LAYERS` layers and :data:`MAX_PARAMS`
    parameters, and 10 finite bounds a side with high > low (the input scaling divides by
    high - low)."""
    where = f"{path}: {META_NAME}"
    try:
        meta = json.loads(raw, object_pairs_hook=_no_duplicates)
    except (ValueError, RecursionError) as exc:  # not JSON, not UTF-8, a 5000-digit number, nested too deep
        raise DQNFileError(f"{where}: not valid JSON ({reason(exc)})") from None
    if not isinstance(meta, dict):
        raise DQNFileError(f"{where}: must be a JSON object, got {type(meta).__name__}")
    if meta.get("format") != META_FORMAT:
        raise DQNFileError(f"{where}: format is {short(meta.get('format'))}, expected {META_FORMAT!r}")
    arch = meta.get("net_arch")
    if not isinstance(arch, list) or len(arch) > MAX_LAYERS:
        raise DQNFileError(f"{where}: net_arch must be a list of at most {MAX_LAYERS} layer sizes, got {short(arch)}")
    for k, units in enumerate(arch):
        if type(units) is not int or not 1 <= units <= MAX_WIDTH:
            raise DQNFileError(f"{where}: net_arch[{k}] is {short(units)}, expected an integer in [1, {MAX_WIDTH}]")
    params = n_params(arch)
    if params > MAX_PARAMS:
        raise DQNFileError(f"{where}: net_arch {arch} has {params:,} parameters, over the limit of {MAX_PARAMS:,}")
    low, high = (_bounds(where, meta.get(key), key) for key in ("input_low", "input_high"))
    for i in range(N_OBS):
        if not (high[i] > low[i] and math.isfinite(high[i] - low[i])):
            raise DQNFileError(f"{where}: input_high[{i}] = {high[i]:g} is not above input_low[{i}] = {low[i]:g}: "
                               "the input scaling divides by their difference")
    return arch, low, high


def _bounds(where: str, values, key: str) -> list[float]:
    """An input bound: a list of :data:`N_OBS` finite numbers."""
    if not isinstance(values, list) or len(values) != N_OBS:
        raise DQNFileError(f"{where}: {key} must be a list of {N_OBS} numbers, got {short(values)}")
    for i, v in enumerate(values):
        if not _finite(v):
            raise DQNFileError(f"{where}: {key}[{i}] is {short(v)}, expected a finite number")
    return [float(v) for v in values]


def _finite(value) -> bool:
    """A JSON number that a float holds finite (not a bool, not an integer of 400 digits)."""
    try:
        return type(value) in (int, float) and math.isfinite(value)
    except OverflowError:  # an integer beyond a float's range
        return False


def _read_state(path: Path, blob: bytes, limit: int) -> dict:
    """``policy.pth``'s state dict: torch's zip, its declared sizes within ``limit`` [bytes] and
    every record's CRC good, before torch reads it with ``weights_only=True``."""
    import torch

    where = f"{path}: policy.pth"
    check_torch_zip(blob, where, ZipLimits(POLICY_MEMBERS, limit, limit), DQNFileError)
    try:
        return torch.load(io.BytesIO(blob), map_location="cpu", weights_only=True)
    except pickle.UnpicklingError:
        raise DQNFileError(f"{path}: not a DQN saved by this project: its policy.pth holds pickled objects other "
                           "than weights, which are never unpickled") from None
    except UNPICKLE_ERRORS as exc:
        raise DQNFileError(f"{where}: unreadable, truncated or altered ({reason(exc)})") from None


def _check_state(path: Path, state, arch: list[int]) -> None:
    """``state`` against the state dict of ``DQNPolicy(net_arch=arch)``: q_net and q_net_target,
    each SB3's ``nn.Sequential`` of Linear layers (at 0, 2, 4 ...) and ReLUs; finite float tensors."""
    import torch

    where = f"{path}: policy.pth"
    if not isinstance(state, dict):
        raise DQNFileError(f"{where}: not a state dict ({type(state).__name__})")
    dims = [N_OBS, *arch, N_MOTION_ACTIONS]
    expected = {}
    for net in ("q_net", "q_net_target"):
        for k, (n_in, n_out) in enumerate(zip(dims, dims[1:])):
            expected[f"{net}.q_net.{2 * k}.weight"] = (n_out, n_in)
            expected[f"{net}.q_net.{2 * k}.bias"] = (n_out,)
    missing, extra = sorted(set(expected) - set(state), key=str), sorted(set(state) - set(expected), key=str)
    if missing or extra:
        raise DQNFileError(f"{where}: does not match net_arch {arch}: lacks {short(missing)}, has unknown "
                           f"{short(extra)}")
    for key, shape in expected.items():
        v = state[key]
        if not (isinstance(v, torch.Tensor) and v.layout == torch.strided and v.is_floating_point()):
            raise DQNFileError(f"{where}: {key} is not a float tensor")
        if tuple(v.shape) != shape:
            raise DQNFileError(f"{where}: {key} has shape {tuple(v.shape)}, expected {shape} for net_arch {arch}")
        bad = (~torch.isfinite(v)).nonzero()
        if len(bad):
            raise DQNFileError(f"{where}: {key}[{', '.join(map(str, bad[0].tolist()))}] holds non-finite values "
                               f"({float(v[tuple(bad[0])]):g})")


class DQNController(Controller):
    """Greedy on the DQN's Q-network (numpy forward pass), observations scaled as in training."""

    name = "dqn"

    def __init__(self, policy, goal_radius: float, input_low, input_high):
        """``policy``, ``input_low``, ``input_high`` as :func:`load_policy` returns them."""
        super().__init__(goal_radius)
        layers = [m for m in policy.q_net.q_net if hasattr(m, "weight")]
        self.weights = [(m.weight.detach().numpy().astype(np.float64), m.bias.detach().numpy().astype(np.float64))
                        for m in layers]
        self.low = np.asarray(input_low, dtype=np.float64)
        self.span = np.asarray(input_high, dtype=np.float64) - self.low

    def q_values(self, obs) -> np.ndarray:
        x = scale(np.asarray(obs, dtype=np.float64), self.low, self.span)
        for k, (w, b) in enumerate(self.weights):
            x = w @ x + b
            if k < len(self.weights) - 1:
                x = np.maximum(x, 0.0)  # SB3's default activation: ReLU
        return x

    def motion_action(self, obs) -> int:
        return int(np.argmax(self.q_values(obs)))

    def batch(self, n_slots: int) -> "DQNBatch":
        return DQNBatch(self)


class DQNBatch(BatchPolicy):
    """The Q-network on a batch (matrix products; their sums round in another order than the
    one-at-a-time forward pass, so an exact near-tie of two Q-values can go the other way)."""

    def __init__(self, ctl: DQNController):
        self.c = ctl

    def motion_actions(self, obs, slots):
        x = scale(obs, self.c.low, self.c.span)
        for k, (w, b) in enumerate(self.c.weights):
            x = x @ w.T + b
            if k < len(self.c.weights) - 1:
                x = np.maximum(x, 0.0)
        return np.argmax(x, axis=1)
