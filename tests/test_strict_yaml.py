"""The strict loader's kept loads (``strict_yaml.load_typed``): one parse per schema and text, fresh instances."""

import pytest

from fwemu_drake import strict_yaml
from fwemu_drake.models.params import DATA_DIR, FixedWingParams
from fwemu_drake.strict_yaml import ParameterError, load_typed


def test_a_file_loaded_again_is_an_equal_fresh_instance_that_its_callers_may_change():
    """The Edge 540 loaded twice: equal, not the same object, nor sharing its lists; changing one changes
    neither the other nor a third load. The second load parses nothing (the kept load is used)."""
    first = load_typed(FixedWingParams, filename=DATA_DIR / "edge540.yaml")
    calls = []
    original = strict_yaml._load_checked
    strict_yaml._load_checked = lambda *args: calls.append(args) or original(*args)
    try:
        second = load_typed(FixedWingParams, filename=DATA_DIR / "edge540.yaml")
    finally:
        strict_yaml._load_checked = original
    assert second == first and second is not first and not calls
    assert second.inertia_diagonal_kg_m2 is not first.inertia_diagonal_kg_m2
    second.mass_kg, second.inertia_diagonal_kg_m2[0] = -1.0, -1.0
    third = load_typed(FixedWingParams, filename=DATA_DIR / "edge540.yaml")
    assert third == first and third.mass_kg > 0.0


def test_different_text_is_loaded_anew_and_bad_text_is_still_refused_by_name():
    """Text with one value changed loads that value; an unknown key is refused by name each time."""
    text = (DATA_DIR / "edge540.yaml").read_text()
    base = load_typed(FixedWingParams, data=text)
    heavier = load_typed(FixedWingParams, data=text.replace("mass_kg: 530.0", "mass_kg: 900.0"))
    assert heavier.mass_kg == 900.0 and base.mass_kg != 900.0
    for _ in range(2):
        with pytest.raises(ParameterError, match="wing_spen"):
            load_typed(FixedWingParams, data=text + "\nwing_spen: 3.0\n")
