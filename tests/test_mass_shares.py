"""TemplateTable(mass_shares="per_colour"), the default: the share check that blur leaves alone."""

import numpy as np
import pytest

from ceilnav import experiments as ex
from ceilnav.recognition import TemplateTable, default_table

SYMBOLS = "08AGKOQW"


@pytest.fixture(scope="module")
def tables():
    base = default_table()  # per_colour is the default
    return {"total": TemplateTable(base.templates, mass_shares="total"), "per_colour": base}


def test_the_default_table_compares_each_colours_split():
    assert default_table().mass_shares == "per_colour"
    assert TemplateTable(default_table().templates).mass_shares == "per_colour"


def test_blurred_cards_pass_the_per_colour_check(tables):
    res = {kind: ex.degradation_sweep("blur", (4.0,), rng=np.random.default_rng(ex.SWEEP_SEED),
                                      n_orientations=1, symbols=SYMBOLS, table=t)
           for kind, t in tables.items()}
    assert res["per_colour"].correct_rate[0] >= 0.85  # sigma 4 px: named
    assert res["total"].correct_rate[0] <= 0.25  # the total shares reject them
    assert not any(r.trials.misnamed.any() for r in res.values())


def test_damaged_cards_are_still_rejected_not_misnamed(tables):
    rej = ex.rejection_experiment(np.random.default_rng(ex.REJECTION_SEED), n_per_kind=1,
                                  damage_levels=(0.3, 0.6), symbols=SYMBOLS,
                                  table=tables["per_colour"])
    assert not rej.damaged.misnamed.any() and not rej.non_landmarks.misnamed.any()
    assert rej.damaged.rejected[rej.damaged.level == 0.6].all()


def test_unknown_mass_shares_is_refused():
    with pytest.raises(ValueError, match="mass_shares must be one of"):
        TemplateTable(default_table().templates, mass_shares="blue")
