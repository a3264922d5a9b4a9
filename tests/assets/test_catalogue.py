import json

import pytest

from sr_mjx.assets.catalogue import (
    CATALOGUE,
    catalogue_entry,
    object_ids,
    resolve_object_id,
)
from sr_mjx.common.errors import SrMjxError, UnknownObjectError

from ..conftest import REFERENCE


def test_sixteen_objects_with_masses():
    """The catalogue holds the 16 SceneReplica objects, each with a positive mass."""
    assert len(object_ids()) == 16
    assert all(e.mass > 0 for e in CATALOGUE.values())


def test_catalogue_matches_published_scenes():
    """Every object of the 20 published scenes is in the catalogue and each of the 16 is used."""
    ref = REFERENCE / "scenereplica_20_scenes.json"
    if not ref.is_file():
        pytest.skip(f"the published scene list is not at {ref} (a checkout without ../shared)")
    scenes = json.loads(ref.read_text())["scenes"]
    used = {o for s in scenes for o in s["nearest_first"]}
    assert used == set(object_ids())


def test_aliases_resolve():
    """An object can be named by full id, number or name."""
    assert resolve_object_id("003") == resolve_object_id("cracker_box") == "003_cracker_box"
    assert catalogue_entry("024_bowl").collision == "shell" and catalogue_entry("003_cracker_box").collision == "hull"


def test_unknown_object_error_lists_valid_ids():
    """An unknown id raises UnknownObjectError (an SrMjxError) naming the bad id and the choices."""
    with pytest.raises(UnknownObjectError) as err:
        resolve_object_id("999_teapot")
    assert isinstance(err.value, SrMjxError)
    assert "999_teapot" in str(err.value) and "003_cracker_box" in str(err.value)
