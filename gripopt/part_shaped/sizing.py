"""The closed-form sizing of an SMS finger (SMS paper §3.3, eqs. 2 and 4): the least
contact area a side needs to hold the part, the compliant insert's stiffness, and the
rigid finger's thickness from the stiffness hierarchy.
"""

from __future__ import annotations

from gripopt.part_shaped.sms_error import SMSError

__all__ = [
    "finger_thickness",
    "insert_stiffness",
    "minimum_area",
]


def minimum_area(F_H: float, mu: float, p_allow: float) -> float:
    """Least contact area per side, m² (SMS paper, eq. 2): Amin = F_H / (2 μ p_allow).

    Parameters
    ----------
    F_H : float, N
        Required holding force.
    mu : float
        Friction coefficient insert–part (> 0).
    p_allow : float, Pa
        Allowable contact pressure of the compliant insert (> 0).
    """
    if not (mu > 0 and p_allow > 0 and F_H >= 0):
        raise SMSError(
            f"minimum_area needs F_H >= 0, mu > 0, p_allow > 0; got {F_H}, {mu}, {p_allow}"
        )
    return F_H / (2.0 * mu * p_allow)


def insert_stiffness(E_insert: float, A: float, b: float) -> float:
    """Insert stiffness k_insert = E_insert·A/b, N/m (SMS paper, eq. 4).

    Parameters
    ----------
    E_insert : float, Pa
        Young's modulus of the compliant insert.
    A : float, m²
        Contact area.
    b : float, m
        Insert thickness.
    """
    return E_insert * A / b


def finger_thickness(
    E_insert: float,
    A_star: float,
    b: float,
    L: float,
    E_finger: float,
    B_star: float,
    alpha: float = 2.0,
) -> float:
    """Least rigid-finger thickness H, m (SMS paper, eq. 4).

    The finger (cantilever, k_finger = 3 E_finger I / L³ with I = B* H³ / 12) and the
    insert (k_insert = E_insert A* / b) act as springs in series; the stiffness hierarchy
    k_finger = α k_insert keeps the compliance in the insert:
    H = L (α · 12 · k_insert / (3 E_finger B*))^(1/3). The total finger thickness along
    x is H + t* + b (:attr:`Selection.total_thickness`).

    Parameters
    ----------
    E_insert : float, Pa
    A_star : float, m²
        Contact area of the selected cell.
    b : float, m
        Insert thickness.
    L : float, m
        Finger length (cantilever from the coupling to the contact).
    E_finger : float, Pa
        Young's modulus of the rigid finger (as printed, e.g. gyroid infill).
    B_star : float, m
        Selected finger width.
    alpha : float
        Stiffness ratio k_finger / k_insert (2 in the paper).
    """
    k_insert = insert_stiffness(E_insert, A_star, b)
    return L * (alpha * 12.0 * k_insert / (3.0 * E_finger * B_star)) ** (1.0 / 3.0)
