"""Strict loading of released checkpoints, saving of pipeline-trained ones, and where weights came from.

A checkpoint file holds a state dict raw (MinkLoc3Dv2's release) or wrapped
as ``{'state_dict': ...}`` (OverlapTransformer, and the files this pipeline
writes) or ``{'model_state_dict': ...}`` (LoGG3D-Net). Files written by
:func:`save_trained` also carry ``qcsa_training``: the training sequences,
steps and seed, so their origin reads "trained on ...".
"""

from __future__ import annotations

import errno
import hashlib
import json
import os
import shutil
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from qcsa.errors import QcsaError

if TYPE_CHECKING:  # torch is imported where it is used: the Snakefile imports this module to resolve paths
    import torch
    from torch import nn

#: The keys that wrap a state dict in the released files (checked in this order).
WRAPPER_KEYS = ("state_dict", "model_state_dict")
#: The key of the training record in checkpoints this pipeline writes.
TRAINING_KEY = "qcsa_training"


class WeightsError(QcsaError, ValueError):
    """A checkpoint that cannot be read or does not match the network: names the file and the keys."""


@dataclass(frozen=True)
class WeightsOrigin:
    """Where a network's weights came from: ``text`` for captions, the file's ``sha256`` (None if untrained)."""

    text: str
    sha256: str | None


def file_sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def _limited(keys: list[str], limit: int = 12) -> str:
    shown = ", ".join(keys[:limit])
    return shown + (f", ... ({len(keys)} in all)" if len(keys) > limit else "")


def _load_failure(exc: Exception) -> str:
    """The reason of a failed ``torch.load``, without torch's advice to retry with ``weights_only=False``
    (unpickling an untrusted file runs its code)."""
    text = str(exc)
    if "WeightsUnpickler error:" in text:
        text = text.split("WeightsUnpickler error:", 1)[1].split("Check the documentation", 1)[0]
    elif "weights_only" in text:
        text = type(exc).__name__
    return " ".join(text.split()) or type(exc).__name__


def check_checkpoint_container(path: str | Path) -> None:
    """WeightsError naming ``path`` unless it is stored as a torch checkpoint is, read without torch (the Snakemake
    start): a complete zip archive (``torch.save`` since torch 1.6) or a pickle (the legacy format)."""
    with open(path, "rb") as handle:
        head = handle.read(4)
    if head[:1] == b"\x80" or (head == b"PK\x03\x04" and zipfile.is_zipfile(path)):
        return
    reason = ("a zip archive without its end, a truncated copy" if head == b"PK\x03\x04"
              else "neither the zip archive of torch.save nor a legacy pickle")  # fmt: skip
    raise WeightsError(f"{path}: not a torch checkpoint ({reason}); replace the file")


def read_checkpoint(path: str | Path) -> tuple[dict[str, torch.Tensor], dict[str, Any] | None]:
    """The state dict of a checkpoint file and its training record (None for a released file)."""
    import torch

    path = Path(path)
    try:
        raw = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise WeightsError(f"{path}: checkpoint file not found") from None
    except Exception as exc:  # unpickling errors have many types
        reason = _load_failure(exc)
        raise WeightsError(f"{path}: not a readable torch checkpoint of tensors ({reason}); the pipeline reads "
                           "tensors only and never unpickles other objects: replace the file") from None  # fmt: skip
    if not isinstance(raw, dict):
        raise WeightsError(f"{path}: expected a state dict or a dict holding one, got {type(raw).__name__}")
    training = raw.get(TRAINING_KEY)
    for key in WRAPPER_KEYS:
        if isinstance(raw.get(key), dict):
            raw = raw[key]
            break
    bad = [str(k) for k, v in raw.items() if not isinstance(k, str) or not isinstance(v, torch.Tensor)]
    if bad:
        raise WeightsError(
            f"{path}: not a state dict (entries that are not tensors: {_limited(bad)}); "
            f"expected a raw state dict or one under {' or '.join(repr(k) for k in WRAPPER_KEYS)}"
        )
    return raw, training


def load_strict(network: nn.Module, path: str | Path) -> WeightsOrigin:
    """Load a checkpoint into ``network`` with no missing, unexpected or mis-shaped key; its origin."""
    path = Path(path)
    state, training = read_checkpoint(path)
    expected = network.state_dict()
    missing = sorted(set(expected) - set(state))
    unexpected = sorted(set(state) - set(expected))
    mismatched = sorted(
        f"{k} {tuple(state[k].shape)} (network: {tuple(expected[k].shape)})"
        for k in set(state) & set(expected)
        if state[k].shape != expected[k].shape
    )
    problems = [
        f"{label} keys: {_limited(keys)}"
        for label, keys in (("missing", missing), ("unexpected", unexpected), ("mis-shaped", mismatched))
        if keys
    ]
    if problems:
        raise WeightsError(
            f"{path}: does not match {type(network).__name__} (strict loading); " + "; ".join(problems)
        )
    network.load_state_dict(state, strict=True)
    digest = file_sha256(path)
    if training is not None:
        return WeightsOrigin(training_text(training), digest)
    card, note = shipped_card(path, digest), card_mismatch(path, digest)
    if note is not None:
        return WeightsOrigin(f"modified {path.name} (sha256 {digest[:12]}; {note})", digest)
    if card is not None:
        trained_on = ", ".join(card["data"]["training"])
        return WeightsOrigin(
            f"shipped {path.name}, trained on {trained_on} (step {card['best_step']} of {card['steps']}, held-out "
            f"recall@1 {card['best_recall_at_1']:.3f}; sha256 {digest[:12]})",
            digest,
        )
    return WeightsOrigin(f"released {path.name} (sha256 {digest[:12]})", digest)


def shipped_card(path: Path, digest: str) -> dict[str, Any] | None:
    """The JSON card beside a checkpoint this project trained (``<name>.json``, weights/README.md) if its sha256
    is the file's, else None (a released file, or a card of another version)."""
    card = read_card(path)
    if card is None or card_sha256(card) != digest:
        return None
    check_caption_keys(card, Path(path).with_suffix(".json"))
    return card


def read_card(path: str | Path) -> dict[str, Any] | None:
    """The JSON card ``<name>.json`` beside checkpoint ``path`` (None without one); WeightsError naming the card
    when it is not a readable JSON object (a truncated copy) or names no checkpoint sha256 (another JSON file)."""
    card_path = Path(path).with_suffix(".json")
    if not card_path.is_file():
        return None
    try:
        card = json.loads(card_path.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise WeightsError(f"{card_path}: not a readable weights card ({exc}); restore it from the repository "
                           "(git checkout) or delete it") from None  # fmt: skip
    if not isinstance(card, dict):
        raise WeightsError(f"{card_path}: a weights card must be a JSON object, got {type(card).__name__}")
    if not isinstance(card_sha256(card), str):
        raise WeightsError(f"{card_path}: not a weights card (no file.sha256 naming the checkpoint it describes, "
                           f"weights/README.md); a JSON file beside {Path(path).name} is read as its card: rename or "
                           "delete it")  # fmt: skip
    return card


#: The card keys a checkpoint's caption reads (:func:`load_strict`), dotted for nested ones.
CAPTION_KEYS = ("data.training", "steps", "best_step", "best_recall_at_1")


def check_caption_keys(card: dict[str, Any], card_path: str | Path) -> None:
    """WeightsError naming ``card_path`` and the key when the card of this very file lacks a key its caption reads."""
    for key in CAPTION_KEYS:
        value: Any = card
        for part in key.split("."):
            value = value.get(part) if isinstance(value, dict) else None
        if value is None or isinstance(value, bool) or not isinstance(value, (int, float, dict, list)):
            raise WeightsError(f"{card_path}: the card of this file has no {key!r} (a number, or the training "
                               "sequences for data.training); restore it from the repository")  # fmt: skip


def card_sha256(card: dict[str, Any]) -> str | None:
    """The checkpoint sha256 a card was written for (None if it names none)."""
    file = card.get("file")
    return file.get("sha256") if isinstance(file, dict) else None


def card_mismatch(path: str | Path, digest: str) -> str | None:
    """Why checkpoint ``path`` (sha256 ``digest``) is not the file its card describes, or None (no card, or the
    card's file, whose caption keys must then be there): a replaced or edited file must not be captioned as the
    shipped or a released one."""
    card = read_card(path)
    if card is None:
        return None
    if card_sha256(card) == digest:
        check_caption_keys(card, Path(path).with_suffix(".json"))
        return None
    return f"its card {Path(path).with_suffix('.json').name} is for sha256 {str(card_sha256(card))[:12]}"


def training_text(training: dict[str, Any]) -> str:
    """Caption text of a training record: the sequences, steps and seed."""
    return f"trained on {', '.join(training['sequences'])} ({training['steps']} steps, seed {training['seed']})"


def shipped_state_dict(network: nn.Module) -> dict[str, torch.Tensor]:
    """``network``'s state dict for a shipped file: the entries of the modules its forward pass never reads
    (``network.UNUSED_MODULES``, e.g. OverlapTransformer's release-only ``linear``, 118 MB) become zero-stride
    zero tensors of their shape and dtype, which ``torch.save`` stores as one element: a strict load still finds
    every key and shape, and the file does not carry weights nothing reads."""
    import torch

    unused = tuple(f"{name}." for name in getattr(network, "UNUSED_MODULES", ()))
    return {
        key: torch.zeros((), dtype=value.dtype).expand(value.shape) if key.startswith(unused) else value
        for key, value in network.state_dict().items()
    }


def save_trained(network: nn.Module, path: str | Path, training: dict[str, Any]) -> None:
    """Write ``network``'s state dict with its training record (sequences, steps, seed, ...) (:func:`save_torch`)."""
    save_torch({"state_dict": network.state_dict(), TRAINING_KEY: training}, path)


def save_torch(value: Any, path: str | Path) -> None:
    """``torch.save`` of ``value`` to ``path`` atomically (no partial file), byte for byte what saving to ``path``
    writes (torch names the archive's folder after the file); OSError naming ``path`` and the free space of its
    device when the write fails (torch reports a full disk as a bare iostream error)."""
    import torch

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(dir=path.parent, prefix=f".{path.name}."))
    try:
        torch.save(value, folder / path.name)
        os.replace(folder / path.name, path)
    except (RuntimeError, OSError) as exc:
        free_mb = shutil.disk_usage(path.parent).free / 1e6
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        message = f"cannot write {path} ({free_mb:.1f} MB free on its device; {reason})"
        raise OSError(getattr(exc, "errno", None) or errno.EIO, message) from None
    finally:
        shutil.rmtree(folder, ignore_errors=True)


def resolve_weights_path(path: str | None, repository: str | Path) -> str | None:
    """A descriptor's ``weights`` path as the jobs will open it: unchanged when absolute, null or present relative
    to the working directory; else the repository's file at that relative path (the shipped ``weights/``) if it
    exists, so a run with another working directory (``snakemake --directory``) finds the shipped checkpoints."""
    if path is None or Path(path).is_absolute() or Path(path).exists():
        return path
    shipped = Path(repository) / path
    return str(shipped) if shipped.is_file() else path
