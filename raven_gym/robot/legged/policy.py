"""Walking-policy runtimes for the joystick interface: obs (85,) -> action (23,).

Formats accepted by :func:`load_policy` (chosen by the file suffix):

* ``.npz`` -- the package's own weight file (what ships): an MLP with built-in input
  normalisation, run with numpy only (no torch needed at run time)::

      x = (o - obs_mean) / obs_std;  h_{i+1} = silu(W_i h_i + b_i);  a = tanh(W_L h_L + b_L)

  keys ``interface`` (= :data:`INTERFACE`), ``obs_mean`` (85,), ``obs_std`` (85,),
  ``w0, b0, ..., w{L}, b{L}`` (``w_i`` of shape (out, in)).
* ``.pt`` / ``.ts`` / ``.torchscript`` -- a TorchScript module mapping a float32 tensor (1, 85)
  to (1, 23) (needs torch). A module exported by ``scripts/distill_walking.py`` (attribute
  ``interface`` = :data:`INTERFACE`, buffers ``obs_mean``, ``obs_std`` and parameters
  ``layers.{i}.weight``, ``layers.{i}.bias``) is run with numpy after a
  numerical check that both give the same actions; any other module runs through torch.
* ``.onnx`` -- an ONNX model with one float32 input of shape (1, 85) and an output of shape
  (1, 23) (the one named ``continuous_actions`` if there are several); needs onnxruntime.

Every loader checks the interface once at load with a zero observation and raises
``ValueError`` naming ``policy_path`` on a missing file, an unreadable file, or wrong shapes.
A policy may still return non-finite actions at run time; the backend turns that into a fall.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Protocol

import numpy as np
from scipy.special import expit

from raven_gym.robot.legged.interface import ACTION_DIM, OBS_DIM

#: Interface tag stored in the package's policy files.
INTERFACE = "t1-joystick-85-23"
POLICY_DIR: Path = Path(__file__).resolve().parent.parent / "policies"
#: The shipped walking policy (numpy weights) and its TorchScript twin.
DEFAULT_POLICY: Path = POLICY_DIR / "t1_walk.npz"
DEFAULT_POLICY_TORCHSCRIPT: Path = POLICY_DIR / "t1_walk.pt"
TORCHSCRIPT_SUFFIXES = (".pt", ".ts", ".torchscript")
SUFFIXES = (".npz", *TORCHSCRIPT_SUFFIXES, ".onnx")


class Policy(Protocol):
    """obs (85,) float64 -> action (23,) float64 (a fresh array)."""

    def __call__(self, obs: np.ndarray) -> np.ndarray: ...


class MlpPolicy:
    """Numpy MLP with input normalisation, SiLU hidden layers and a tanh output (float32).

    Args:
        obs_mean, obs_std: (85,) normalisation (std > 0).
        weights: list of (out_i, in_i) matrices; biases: list of (out_i,) vectors; the first
            layer takes 85 inputs, the last gives 23 outputs.

    The normalisation is folded into the first layer (W0 (o - m) / s + b0 = W0' o + b0') and
    every bias into its matrix as an extra column multiplying a constant 1 kept at the end of
    each layer's input buffer, so a layer is one matrix-vector product, one ``expit`` and one
    multiply (silu(x) = x expit(x)). Weights are float32: for batch 1 this is about twice as fast
    as float64 numpy and faster than torch; the actions agree with a float64 evaluation to
    about 1e-6.
    """

    def __init__(
        self,
        obs_mean: np.ndarray,
        obs_std: np.ndarray,
        weights: list[np.ndarray],
        biases: list[np.ndarray],
    ) -> None:
        scale = 1.0 / np.asarray(obs_std, dtype=np.float64)
        w = [np.asarray(x, dtype=np.float64) for x in weights]
        b = [np.asarray(x, dtype=np.float64).copy() for x in biases]
        b[0] = b[0] - w[0] @ (np.asarray(obs_mean, dtype=np.float64) * scale)
        w[0] = w[0] * scale[None, :]
        self.weights = w  # float64, folded normalisation (reference evaluation)
        self.biases = b
        self._aug = [np.ascontiguousarray(np.hstack([x, y[:, None]]), dtype=np.float32)
                     for x, y in zip(w, b)]
        # layer inputs with a trailing constant 1: obs buffer, then each hidden layer's output
        self._inputs = [np.ones(x.shape[1] + 1, dtype=np.float32) for x in w]
        self._gate = [np.empty(x.shape[0], dtype=np.float32) for x in w[:-1]]

    @property
    def hidden_sizes(self) -> tuple[int, ...]:
        return tuple(x.shape[0] for x in self.weights[:-1])

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        bufs, gates, mats = self._inputs, self._gate, self._aug
        bufs[0][:-1] = obs
        for i, gate in enumerate(gates):
            out = bufs[i + 1][:-1]
            np.matmul(mats[i], bufs[i], out=out)
            expit(out, out=gate)
            np.multiply(out, gate, out=out)
        a = (mats[-1] @ bufs[-1]).astype(np.float64)
        return np.tanh(a, out=a)

    def reference(self, obs: np.ndarray) -> np.ndarray:
        """The same network in float64 without the folding tricks (for checks)."""
        h = np.asarray(obs, dtype=np.float64)
        for w, b in zip(self.weights[:-1], self.biases[:-1]):
            x = w @ h + b
            h = x / (1.0 + np.exp(-x))
        return np.tanh(self.weights[-1] @ h + self.biases[-1])


def _arg(path: object) -> str:
    return f"policy_path={str(path)!r}"


def load_npz(path: Path) -> MlpPolicy:
    """The package's weight file (see the module docstring)."""
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except Exception as exc:
        raise ValueError(f"{_arg(path)} is not a readable .npz weight file: {exc}") from None
    tag = str(data.get("interface", ""))
    if tag != INTERFACE:
        raise ValueError(
            f"{_arg(path)} has interface {tag!r}; this backend needs {INTERFACE!r} "
            f"({OBS_DIM} observations -> {ACTION_DIM} joint targets)"
        )
    n = sum(1 for k in data if k.startswith("w") and k[1:].isdigit())
    try:
        weights = [data[f"w{i}"] for i in range(n)]
        biases = [data[f"b{i}"] for i in range(n)]
        mean, std = data["obs_mean"], data["obs_std"]
    except KeyError as exc:
        raise ValueError(f"{_arg(path)} lacks the array {exc}") from None
    return _checked_mlp(path, mean, std, weights, biases)


def _checked_mlp(path, mean, std, weights, biases) -> MlpPolicy:
    shapes_ok = (
        len(weights) >= 1
        and np.shape(mean) == (OBS_DIM,)
        and np.shape(std) == (OBS_DIM,)
        and np.shape(weights[0])[1:] == (OBS_DIM,)
        and np.shape(weights[-1])[0] == ACTION_DIM
        and all(np.ndim(w) == 2 for w in weights)
        and all(np.shape(b) == (np.shape(w)[0],) for w, b in zip(weights, biases))
        and all(np.shape(weights[i + 1])[1] == np.shape(weights[i])[0]
                for i in range(len(weights) - 1))
    )
    if not shapes_ok:
        raise ValueError(
            f"{_arg(path)}: the MLP must map {OBS_DIM} inputs to {ACTION_DIM} outputs with "
            f"matching layer shapes, got weights {[np.shape(w) for w in weights]}, "
            f"normalisation {np.shape(mean)}/{np.shape(std)}"
        )
    if not (np.all(np.isfinite(std)) and np.all(np.asarray(std) > 0)):
        raise ValueError(f"{_arg(path)}: obs_std must be finite and > 0")
    return MlpPolicy(mean, std, weights, biases)


class TorchScriptPolicy:
    """A TorchScript module (1, 85) float32 -> (1, 23), run under ``torch.inference_mode``."""

    def __init__(self, module) -> None:
        import torch

        self._torch = torch
        self.module = module

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        torch = self._torch
        with torch.inference_mode():
            x = torch.from_numpy(np.asarray(obs, dtype=np.float32).reshape(1, OBS_DIM))
            y = self.module(x)
        return np.asarray(y, dtype=np.float64).reshape(-1)


def load_torchscript(path: Path) -> Policy:
    """A TorchScript file; the package's own export runs with numpy (same actions)."""
    try:
        import torch
    except ImportError:
        raise ValueError(
            f"{_arg(path)} is a TorchScript file, which needs torch (pip install torch); "
            f"the shipped policy {DEFAULT_POLICY.name} needs numpy only"
        ) from None
    try:
        module = torch.jit.load(str(path), map_location="cpu")
        module.eval()
    except Exception as exc:
        raise ValueError(f"{_arg(path)} is not a loadable TorchScript module: {exc}") from None
    runtime: Policy = TorchScriptPolicy(module)
    if getattr(module, "interface", None) == INTERFACE:
        sd = {
            k: v.detach().cpu().numpy().astype(np.float64)
            for k, v in module.state_dict().items()
        }
        n = sum(1 for k in sd if k.startswith("layers.") and k.endswith(".weight"))
        keys = [f"layers.{i}.{p}" for i in range(n) for p in ("weight", "bias")]
        if n and all(k in sd for k in (*keys, "obs_mean", "obs_std")):
            mlp = _checked_mlp(
                path, sd["obs_mean"], sd["obs_std"],
                [sd[f"layers.{i}.weight"] for i in range(n)],
                [sd[f"layers.{i}.bias"] for i in range(n)],
            )
            probe = np.random.default_rng(0).normal(size=(4, OBS_DIM))
            same = all(
                np.allclose(mlp(o), _call_checked(path, runtime, o), atol=1e-4) for o in probe
            )
            if same:
                runtime = mlp
    return runtime


class OnnxPolicy:
    """An ONNX model run by onnxruntime on one CPU thread."""

    def __init__(self, session, input_name: str, output_name: str) -> None:
        self.session = session
        self._input = input_name
        self._output = [output_name]

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        x = np.asarray(obs, dtype=np.float32).reshape(1, OBS_DIM)
        (y,) = self.session.run(self._output, {self._input: x})
        return np.asarray(y, dtype=np.float64).reshape(-1)


def load_onnx(path: Path) -> OnnxPolicy:
    """An ONNX file (needs onnxruntime, imported only here)."""
    try:
        import onnxruntime as ort
    except ImportError:
        raise ValueError(
            f"{_arg(path)} is an ONNX file, which needs onnxruntime (pip install onnxruntime)"
        ) from None
    try:
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        opts.inter_op_num_threads = 1
        session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    except Exception as exc:
        raise ValueError(f"{_arg(path)} is not a loadable ONNX model: {exc}") from None
    inputs = session.get_inputs()
    if len(inputs) != 1:
        raise ValueError(f"{_arg(path)} must have one input (1, {OBS_DIM}), has {len(inputs)}")
    outputs = session.get_outputs()
    names = [o.name for o in outputs]
    out = "continuous_actions" if "continuous_actions" in names else names[0]
    return OnnxPolicy(session, inputs[0].name, out)


def _call_checked(path: object, policy: Policy, obs: np.ndarray) -> np.ndarray:
    try:
        a = np.asarray(policy(obs), dtype=np.float64)
    except Exception as exc:
        raise ValueError(
            f"{_arg(path)} does not accept a ({OBS_DIM},) observation (the T1 joystick "
            f"interface: {OBS_DIM} observations -> {ACTION_DIM} joint targets): {exc}"
        ) from None
    if a.size != ACTION_DIM:
        raise ValueError(
            f"{_arg(path)} returns {a.size} values for one observation; the T1 joystick "
            f"interface needs {ACTION_DIM} joint targets"
        )
    return a.reshape(ACTION_DIM)


def load_policy(path: str | os.PathLike | None = None) -> Policy:
    """Load a walking policy (``None``: the shipped one) and check its interface.

    Raises:
        ValueError: missing file, unknown suffix, unreadable file, wrong input/output shape,
            or a missing optional runtime (torch, onnxruntime); the message names
            ``policy_path``.
    """
    p = DEFAULT_POLICY if path is None else Path(path)
    if not p.is_file():
        raise ValueError(f"{_arg(p)} does not exist or is not a file")
    suffix = p.suffix.lower()
    if suffix == ".npz":
        policy: Policy = load_npz(p)
    elif suffix in TORCHSCRIPT_SUFFIXES:
        policy = load_torchscript(p)
    elif suffix == ".onnx":
        policy = load_onnx(p)
    else:
        raise ValueError(f"{_arg(p)} must end in one of {list(SUFFIXES)}, got {suffix!r}")
    a = _call_checked(p, policy, np.zeros(OBS_DIM))
    if not all(map(math.isfinite, a.tolist())):
        raise ValueError(f"{_arg(p)} returns non-finite actions for a zero observation")
    return policy


__all__ = [
    "DEFAULT_POLICY",
    "DEFAULT_POLICY_TORCHSCRIPT",
    "INTERFACE",
    "MlpPolicy",
    "OnnxPolicy",
    "Policy",
    "TorchScriptPolicy",
    "load_policy",
]
