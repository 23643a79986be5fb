"""SceneSpec: canonical JSON round trip, versioning and errors that name the bad field."""

import json

import pytest

from moca_sim.errors import SpecError
from moca_sim.scene import SceneSpec, generate_scene


@pytest.fixture(scope="module")
def kitchen_json() -> str:
    return generate_scene("Kitchen", 3).to_json()


def test_round_trip_gives_the_same_bytes(kitchen_json):
    spec = SceneSpec.from_json(kitchen_json)
    assert spec.to_json() == kitchen_json
    assert spec.hash() == SceneSpec.from_json(kitchen_json).hash()


def _mutated(text: str, edit) -> str:
    data = json.loads(text)
    edit(data)
    return json.dumps(data)


def test_wrong_version_is_refused(kitchen_json):
    with pytest.raises(SpecError, match="version"):
        SceneSpec.from_json(_mutated(kitchen_json, lambda d: d.update(version=99)))


@pytest.mark.parametrize(
    "edit, field",
    [
        (lambda d: d["objects"][0].update(size="big"), "objects[0].size"),
        (lambda d: d["objects"][1].update(size=[0.1, -0.2, 0.1]), "objects[1].size"),
        (lambda d: d["fixtures"][2].update(object_type="Spaceship"), "fixtures[2].object_type"),
        (lambda d: d["fixtures"][0].pop("pos"), "fixtures[0].pos"),
        (lambda d: d["walls"][0].update(height="tall"), "walls[0].height"),
        (lambda d: d.update(room_type="Garage"), "room_type"),
        (lambda d: d["objects"][0].update(parent="Nowhere|+0|+0|+0"), "objects[0].parent"),
        (lambda d: d["objects"][0].update(colour="red"), "objects[0].colour"),
        (lambda d: d["lights"][0].update(pos=[1, 2]), "lights[0].pos"),
    ],
)
def test_malformed_field_is_named(kitchen_json, edit, field):
    with pytest.raises(SpecError) as err:
        SceneSpec.from_json(_mutated(kitchen_json, edit))
    assert err.value.field == field
    assert field in str(err.value)


def test_not_json_is_refused():
    with pytest.raises(SpecError, match="not valid JSON"):
        SceneSpec.from_json("{not json")
