"""Upload a local LeRobotDataset with LeRobot's own ``push_to_hub`` (data, meta, videos, dataset card, ``v3.0`` tag).

``HF_ENDPOINT`` selects the hub. huggingface_hub's ``RepoCard.validate`` posts to
huggingface.co whatever the endpoint, which would send a private hub's dataset card to
the public site (and fails offline); while pushing we route it to the chosen endpoint.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from lerobot_egobridge.errors import EgoBridgeError

PUBLIC_ENDPOINT = "https://huggingface.co"


@contextmanager
def _card_validation_on_endpoint() -> Iterator[None]:
    from huggingface_hub import constants, repocard
    from huggingface_hub.utils import get_session, hf_raise_for_status

    endpoint = constants.ENDPOINT.rstrip("/")
    if endpoint == PUBLIC_ENDPOINT:
        yield
        return
    original = repocard.RepoCard.validate

    def validate(card: repocard.RepoCard, repo_type: str | None = None) -> None:
        body = {"repoType": repo_type or card.repo_type, "content": str(card)}
        response = get_session().post(f"{endpoint}/api/validate-yaml", json=body, headers={"Accept": "text/plain"})
        if response.status_code == 400:
            raise ValueError(response.text)
        hf_raise_for_status(response)

    repocard.RepoCard.validate = validate
    try:
        yield
    finally:
        repocard.RepoCard.validate = original


def push_dataset(root: Path, repo_id: str, private: bool = False, branch: str | None = None) -> str:
    """Load ``root`` as a LeRobotDataset named ``repo_id``, upload it and return its hub URL."""
    import httpx
    from huggingface_hub import constants
    from huggingface_hub.errors import HfHubHTTPError, OfflineModeIsEnabled
    from lerobot.datasets.lerobot_dataset import LeRobotDataset

    if not (root / "meta" / "info.json").is_file():
        raise EgoBridgeError(f"{root}: not a LeRobotDataset folder (no meta/info.json)")
    try:
        dataset = LeRobotDataset(repo_id, root=root)
    except Exception as err:  # noqa: BLE001 - any load failure means "not a valid dataset" to the user
        raise EgoBridgeError(f"{root}: cannot be loaded as a LeRobotDataset ({type(err).__name__}: {err})") from None
    try:
        with _card_validation_on_endpoint():
            dataset.push_to_hub(branch=branch, private=private or None)
    except OfflineModeIsEnabled:
        raise EgoBridgeError(f"{root}: HF_HUB_OFFLINE is set; unset it to push to {constants.ENDPOINT}") from None
    except (HfHubHTTPError, httpx.HTTPError, OSError) as err:
        first = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise EgoBridgeError(f"{root}: upload to {constants.ENDPOINT} failed ({first})") from None
    return f"{constants.ENDPOINT}/datasets/{repo_id}"
