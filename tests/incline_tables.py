"""Reference numbers of docs/incline.md §6.2 (Table 2) shared by the incline tests."""

import numpy as np

Y5 = np.array([0.0, 0.25, 0.5, 0.75, 1.0])

# docs/incline.md §6.2, Table 2 (sigma = 0.9, varsigma = varsigma' = 0.5), as printed. Each entry is
# compared within half a unit of its last printed digit.
TABLE2 = {
    ("laminar", "u"): ["0.9", "0.6529", "0.0299", "-1.0275", "-1.8161"],
    ("laminar", "nu"): ["0.51", "0.4832", "0.4572", "0.4319", "0.4076"],
    ("zero_order", "u"): ["0.9", "0.6513", "-0.0247", "-1.175", "-2.0251"],
    ("zero_order", "nu"): ["0.51", "0.4815", "0.4549", "0.4297", "0.4054"],
    ("zero_order", "T"): ["0.105", "0.02014", "0.00242", "0.00041", "0.00029"],
    ("first_order", "u"): ["0.9", "0.6516", "-0.0233", "-1.1711", "-2.0178"],
    ("first_order", "nu"): ["0.51", "0.4815", "0.4549", "0.4297", "0.4055"],
    ("first_order", "T"): ["0.105", "0.02083", "0.00307", "0.00144", "0.00201"],
    ("first_order", "e"): ["0.155", "0.07083", "0.05307", "0.05144", "0.05201"],
}
TABLE2_DT0_ZERO_ORDER = "-0.55348"


def half_unit(text):
    decimals = len(text.split(".")[1]) if "." in text else 0
    return 0.5 * 10.0**-decimals
