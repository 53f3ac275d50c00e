"""The paper's Tables 1 and 2 (RouteExplainer, PAKDD 2024): the figures rex is set beside.

Table 1: macro-F1 in percent on actual routes, by (problem, N) and method (classifier
variant names as in ``configs/model``, annotators by solver name). Table 2: the overall
class ratio of each training split (128K instances), in rex's class order. The paper's
PCTSPTW labels compare with PCTSP where rex's compare with TSPTW (docs/architecture.md),
so its PCTSPTW row is a reference point, not the same task.
"""

from __future__ import annotations

#: the note on the row of the annotator that made a dataset's labels (its F1 is 100 % by
#: construction), shared by the evaluation's tables and the report
LABELS_NOTE = "made the labels: 100 % by construction"

# paper Table 1, actual routes, macro-F1 %: (problem, N) -> variant -> value
PAPER = {
    ("tsptw", 20): {"ec_ce": 94.5, "ec_cbce": 94.5, "ec_scbce": 94.2, "ec_minus_enc_scbce": 93.1,
                    "ec_minus_dec_cbce": 90.9, "ortools": 96.5, "concorde": 100.0},
    ("tsptw", 50): {"ec_ce": 93.1, "ec_cbce": 93.1, "ec_scbce": 92.5, "ec_minus_enc_scbce": 92.0,
                    "ec_minus_dec_cbce": 90.8, "ortools": 94.3, "concorde": 99.9},
    ("pctsp", 20): {"ec_ce": 90.2, "ec_cbce": 89.9, "ec_scbce": 89.9, "ec_minus_enc_scbce": 78.4,
                    "ec_minus_dec_cbce": 84.4, "ortools": 93.5, "concorde": 99.9},
    ("pctsp", 50): {"ec_ce": 84.8, "ec_cbce": 84.4, "ec_scbce": 84.7, "ec_minus_enc_scbce": 75.5,
                    "ec_minus_dec_cbce": 79.2, "ortools": 84.9, "concorde": 99.6},
    ("pctsptw", 20): {"ec_ce": 78.4, "ec_cbce": 78.7, "ec_scbce": 76.6, "ec_minus_enc_scbce": 66.8,
                      "ec_minus_dec_cbce": 76.1},
    ("pctsptw", 50): {"ec_ce": 69.2, "ec_cbce": 69.0, "ec_scbce": 67.4, "ec_minus_enc_scbce": 60.8,
                      "ec_minus_dec_cbce": 65.6},
    ("cvrp", 20): {"ec_ce": 91.1, "ec_cbce": 91.1, "ec_scbce": 90.5, "ec_minus_enc_scbce": 83.5,
                   "ec_minus_dec_cbce": 88.6, "ortools": 93.5, "concorde": 90.5},
    ("cvrp", 50): {"ec_ce": 88.9, "ec_cbce": 88.9, "ec_scbce": 88.2, "ec_minus_enc_scbce": 82.8,
                   "ec_minus_dec_cbce": 87.1, "ortools": 89.1, "concorde": 96.3},
}  # fmt: skip

# paper Table 2, training split, class ratio %: (problem, N) -> shares in rex's class order
# (route_length, then time_window, prize_penalty or capacity: the paper's order too)
PAPER_CLASS_RATIOS = {
    ("tsptw", 20): (61.9, 38.1), ("tsptw", 50): (35.0, 65.0),
    ("pctsp", 20): (50.9, 49.1), ("pctsp", 50): (50.2, 49.8),
    ("pctsptw", 20): (43.8, 33.6, 22.6), ("pctsptw", 50): (47.5, 35.7, 16.8),
    ("cvrp", 20): (56.1, 43.9), ("cvrp", 50): (48.3, 51.7),
}  # fmt: skip


def paper_size(problem: str, customers: int) -> int:
    """The N of the paper's table that a dataset of ``customers`` customers is compared with.

    The paper's TSPTW-N has N - 1 customers and the depot (the reference code counts the
    depot in N for TSPTW only), so 19 TSPTW customers are its TSPTW-20; every
    other dataset, rex's 20-customer TSPTW included, is compared with N = ``customers``.
    """
    if problem == "tsptw" and (problem, customers + 1) in PAPER:
        return customers + 1
    return customers


def paper_f1(problem: str, customers: int, method: str) -> float | None:
    """The paper's macro-F1 (%) of ``method`` on actual routes, or None where it has none.

    A variant trained differently and named ``<variant>+<how>`` (``ec_ce+dihedral``),
    or a repeated variant named by its run directory (``ec_ce (run_2)``), is compared
    with the paper's ``<variant>``.
    """
    size = paper_size(problem, customers)
    return PAPER.get((problem, size), {}).get(method.split(" (", 1)[0].split("+", 1)[0])


def paper_class_ratio(problem: str, customers: int) -> tuple[float, ...] | None:
    """The paper's class ratio (%, Table 2) of the training split a dataset of ``customers``
    customers is compared with (:func:`paper_size`), or None where the paper has none."""
    return PAPER_CLASS_RATIOS.get((problem, paper_size(problem, customers)))


def task_difference(
    problem: str, customers: int, cvrp_kept: str = "unserved", pctsptw_compared: str = "tsptw"
) -> str | None:
    """How a dataset's labelling task differs from the one the paper scored, or None if it does not.

    Parameters
    ----------
    problem, customers
        The dataset's problem and number of customers.
    cvrp_kept
        The CVRP kept rule its labels were made with (``rex.annotate.KEPT_RULES``).
    pctsptw_compared
        PCTSPTW's second compared problem (``rex.annotate.PCTSPTW_COMPARED``). With
        ``pctsp`` the task is the reference code's; rex numbers its classes 0 / 2 / 1
        where the code has 0 / 1 / 2, which macro-F1 does not see.
    """
    size = paper_size(problem, customers)
    if (problem, size) not in PAPER:
        return None
    if problem == "tsptw" and size == customers:
        return (
            f"the paper's TSPTW-{size} has {size - 1} customers and the depot (its N counts the "
            f"depot), this dataset {customers}: one decision more per route"
        )
    if problem == "pctsptw" and pctsptw_compared != "pctsp":
        return (
            "the paper's PCTSPTW labels (the reference code's) compare with the PCTSP, rex's with "
            "the TSPTW (the paper's text): class 1 means another thing and the class ratios "
            "differ, so the paper's figures are a reference point, not the same task "
            "(pctsptw_compared: pctsp makes the paper's)"
        )
    if problem == "cvrp" and cvrp_kept != "reference":
        return (
            "rex's CVRP labels leave out the customers earlier vehicles served; the paper's (the "
            "reference code's) keep them when they fit the load (cvrp_kept: reference makes those)"
        )
    return None
