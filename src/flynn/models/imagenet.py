"""torchvision's ImageNet weights for the CNN backbones, downloaded by ``flynn.download``
(streamed, resumable, sha256-verified, renamed only when whole).

The authors built both backbones with torchvision's DEFAULT weights (docs/sources.md#c8):
EfficientNet-B0 IMAGENET1K_V1 and MobileNetV3-large IMAGENET1K_V2; the 1-channel stem is
re-initialised afterwards (``VisionGRU``). torchvision names each file after the first eight
hex digits of its sha256, and checks only those; here the whole hash is pinned where it is
published, and otherwise the file must match the name's prefix and load into the backbone
before its full hash is recorded (``<file>.sha256``) and enforced from then on.
"""

from __future__ import annotations

import logging
import pickle
from collections.abc import Callable
from pathlib import Path

from flynn.download import download, pinned_or_recorded, record_path, write_record
from flynn.errors import DownloadError

LOGGER = logging.getLogger("flynn.imagenet")

BASE_URL = "https://download.pytorch.org/models/"
FILES = {
    "efficientnet": "efficientnet_b0_rwightman-7f5810bc.pth",  # EfficientNet_B0 IMAGENET1K_V1
    "mobilenet": "mobilenet_v3_large-5c1a4163.pth",  # MobileNet_V3_Large IMAGENET1K_V2
}
# Full sha256 published for the file (21,444,401 bytes); the MobileNet V2 file has none.
PINNED_SHA256 = {
    "efficientnet_b0_rwightman-7f5810bc.pth": (
        "7f5810bc96def8f7552d5b7e68d53c4786f81167d28291b21c0d90e1fca14934"
    ),
}


def weights_path(backbone: str, root: str | Path) -> Path:
    """Where ``backbone``'s ImageNet weights are in the folder ``root`` (the DAG's:
    results/raw/imagenet)."""
    if backbone not in FILES:
        raise ValueError(f"no ImageNet weights for {backbone!r} (expected {', '.join(FILES)})")
    return Path(root) / FILES[backbone]


def name_prefix(name: str) -> str:
    """The hash prefix torchvision puts in a weight file's name (``...-7f5810bc.pth``)."""
    return name.rsplit("-", 1)[1].split(".", 1)[0]


def state_dict_problem(path: Path, backbone: str) -> str | None:
    """Why ``path`` is not ``backbone``'s torchvision state dict, or None when it loads."""
    # Here, not at the top: torch and torchvision cost seconds to import, and the Snakefile
    # reads this module's file names at every start; only this check and the CNN baselines
    # need them, never a connectome model's job.
    import torch
    import torchvision

    from flynn.models.vision_gru import BACKBONES

    factory = BACKBONES[backbone][0]
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
        getattr(torchvision.models, factory)(weights=None).load_state_dict(state, strict=True)
    except (RuntimeError, OSError, EOFError, ValueError, KeyError, pickle.UnpicklingError) as error:
        return f"not a {factory} state dict ({type(error).__name__})"
    return None


def fetch(
    backbone: str,
    dest: str | Path,
    base_url: str = BASE_URL,
    *,
    retries: int = 5,
    backoff_s: float = 1.0,
    log: Callable[[str], None] = LOGGER.info,
) -> dict[str, str | bool]:
    """Download ``backbone``'s ImageNet weights to ``dest`` and verify them; what happened."""
    dest = Path(dest)
    name = FILES[backbone]
    url = base_url + name
    record = record_path(dest)
    pin = pinned_or_recorded(name, dest, PINNED_SHA256)  # the published hash, else the record
    digest = download(
        url,
        dest,
        sha256=pin,
        retries=retries,
        backoff_s=backoff_s,
        log=log,
        mismatch_hint=(
            f"if {record} came from a bad download, delete it and rerun"
            if record.is_file() and name not in PINNED_SHA256
            else "the file at the URL is not torchvision's"
        ),
        offline_hint=(
            f"put {name} in a folder and set models.vision.imagenet_base_url: "
            "file:///that/folder/ (or models.vision.pretrained: random)"
        ),
    )
    problem = None
    if not digest.startswith(name_prefix(name)):
        problem = f"sha256 {digest} does not start with {name_prefix(name)}, as its name says"
    elif pin is None:
        problem = state_dict_problem(dest, backbone)
    if problem is not None:
        dest.unlink(missing_ok=True)
        raise DownloadError(f"{url}: {problem}; the download was deleted and no hash recorded")
    recorded = False
    if pin is None:
        write_record(dest, digest)
        recorded = True
        log(f"{name}: no published sha256; recorded {digest} in {record.name}")
    else:
        log(f"{name}: sha256 verified ({digest})")
    return {"url": url, "sha256": digest, "pinned": name in PINNED_SHA256, "recorded": recorded}
