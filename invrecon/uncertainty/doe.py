"""Two-level factorial designs of experiments: designs, their alias structure, effects and ANOVA.

A design is a matrix of coded levels, -1 (low) and +1 (high), one row per trial and one column per
factor (seed 002; Montgomery, *Design and Analysis of Experiments*, ch. 6 and 8). The designs come
from generators (pyDOE3's ``ff2n`` and ``fracfact``) or from a CSV file; their defining relation is
computed from the columns themselves, so that a design read from a file is checked, not trusted.

Effects are in coded units: the effect of a factor is the mean response at its high level minus the
mean at its low level, twice the least-squares coefficient of its column. Two-factor interactions
are estimated as alias chains (the interactions whose product columns are the same up to sign).
The ANOVA is an ordinary least-squares fit (statsmodels) of the main effects and, where that leaves
residual degrees of freedom, of the interaction chains; otherwise the interaction chains are pooled
into the residual (see :func:`analyse_design`).
"""

from __future__ import annotations

import csv
import dataclasses
import itertools
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

ALPHA = 0.05
"""The significance level of seed 002: an effect is significant when p < 0.05."""

MAX_DEFINING_WORDS = 2**12
"""The most words of a defining relation enumerated (a design of 2^12 fractions or fewer)."""


@dataclasses.dataclass(frozen=True)
class Design:
    """A two-level design: factor names and a (runs, factors) matrix of -1.0 and +1.0."""

    factors: tuple[str, ...]
    matrix: np.ndarray

    def __post_init__(self) -> None:
        matrix = np.asarray(self.matrix, dtype=float)
        if matrix.ndim != 2 or matrix.shape[1] != len(self.factors):
            raise ValueError(
                f"design: a matrix of shape {matrix.shape} does not have one column for each of the "
                f"{len(self.factors)} factors"
            )
        if not np.all(np.isin(matrix, (-1.0, 1.0))):
            raise ValueError("design: every level must be -1 (low) or +1 (high) in a two-level design")
        if len(set(self.factors)) != len(self.factors):
            raise ValueError(f"design: factor names repeat in {list(self.factors)}; each must be unique")
        object.__setattr__(self, "matrix", matrix)
        object.__setattr__(self, "factors", tuple(self.factors))

    @property
    def runs(self) -> int:
        """The number of trials."""
        return self.matrix.shape[0]


def full_factorial(factors: Sequence[str]) -> Design:
    """The full 2^k factorial design of ``factors`` (pyDOE3 ``ff2n``)."""
    from pyDOE3 import ff2n

    return Design(tuple(factors), ff2n(len(factors)))


def fractional_factorial(factors: Sequence[str], generators: str) -> Design:
    """The fractional factorial design of the generator string, pyDOE3 ``fracfact`` style.

    Parameters
    ----------
    factors : names of the columns, one for each word of ``generators``.
    generators : base factors as single letters and generated ones as their products, such as
        ``"a b c ab ac bc abc"`` (a 2^(7-4) design) or ``"a b c d abcd"`` (2^(5-1), resolution V).
    """
    from pyDOE3 import fracfact

    words = generators.split()
    if len(words) != len(factors):
        raise ValueError(
            f"generators {generators!r}: {len(words)} columns for {len(factors)} factors; give one each"
        )
    return Design(tuple(factors), fracfact(generators))


def generated_design(factors: Sequence[str], resolution: int = 4) -> Design:
    """The smallest regular design of at least ``resolution`` for ``factors`` (pyDOE3).

    A full factorial where no fraction reaches the resolution (three factors or fewer for IV).
    """
    from pyDOE3 import fracfact_by_res

    if len(factors) < 2:
        raise ValueError(f"a design needs at least 2 factors; {len(factors)} given")
    try:
        matrix = fracfact_by_res(len(factors), resolution)
    except ValueError:
        return full_factorial(factors)
    design = Design(tuple(factors), matrix)
    if design.runs >= 2 ** len(factors):
        return full_factorial(factors)
    return design


def read_design(path: str | Path) -> Design:
    """A design from a CSV file: a header of factor names, then one row of -1/+1 levels per trial.

    A first column named ``trial`` (or ``run``) numbers the trials and is not a factor.
    """
    path = Path(path)
    with path.open(newline="", encoding="utf-8") as file:
        rows = [row for row in csv.reader(file) if row and any(cell.strip() for cell in row)]
    if len(rows) < 3:
        raise ValueError(f"{path}: a design needs a header of factor names and at least two trials")
    header = [cell.strip() for cell in rows[0]]
    skip = 1 if header[0].lower() in ("trial", "run") else 0
    levels = []
    for number, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise ValueError(f"{path}: line {number} has {len(row)} columns; the header has {len(header)}")
        try:
            values = [float(cell) for cell in row[skip:]]
        except ValueError:
            raise ValueError(f"{path}: line {number}: levels must be -1 or +1, got {row[skip:]}") from None
        if any(value not in (-1.0, 1.0) for value in values):
            raise ValueError(f"{path}: line {number}: levels must be -1 or +1, got {row[skip:]}")
        levels.append(values)
    return Design(tuple(header[skip:]), np.asarray(levels))


def _effect_name(factors: Sequence[str], indices: Sequence[int]) -> str:
    return ":".join(factors[i] for i in sorted(indices))


def _column(matrix: np.ndarray, indices: Sequence[int]) -> np.ndarray:
    return np.prod(matrix[:, list(indices)], axis=1) if indices else np.ones(matrix.shape[0])


def _gf2_null_space(bits: np.ndarray) -> list[np.ndarray]:
    """A basis of the null space of a 0/1 matrix over GF(2), by Gauss-Jordan elimination."""
    rows, cols = bits.shape
    reduced = bits.copy() % 2
    pivots = []
    row = 0
    for col in range(cols):
        hits = np.nonzero(reduced[row:, col])[0]
        if hits.size == 0:
            continue
        pivot = row + hits[0]
        reduced[[row, pivot]] = reduced[[pivot, row]]
        for other in range(rows):
            if other != row and reduced[other, col]:
                reduced[other] ^= reduced[row]
        pivots.append(col)
        row += 1
        if row == rows:
            break
    basis = []
    for free in (c for c in range(cols) if c not in pivots):
        vector = np.zeros(cols, dtype=np.int64)
        vector[free] = 1
        for r, col in enumerate(pivots):
            vector[col] = reduced[r, free]
        basis.append(vector)
    return basis


@dataclasses.dataclass(frozen=True)
class Word:
    """A word of the defining relation: the product of these factors is the constant ``sign``."""

    factors: tuple[int, ...]
    sign: int

    def name(self, names: Sequence[str]) -> str:
        """As written in a defining relation: ``I = +A:B:D``."""
        return ("+" if self.sign > 0 else "-") + _effect_name(names, self.factors)


@dataclasses.dataclass(frozen=True)
class AliasStructure:
    """The defining relation of a design and what it implies.

    Attributes
    ----------
    words : the words of the defining relation (every product of columns that is constant).
    resolution : the length of the shortest word; None for a design with no word (a full factorial).
    orthogonal : whether every column is balanced and the columns are mutually orthogonal.
    aliases : for each main effect and two-factor interaction (``"A"``, ``"A:B"``), its aliases of
        order three or less, signed (``"-C:D"``).
    chains : the two-factor interaction alias chains estimable apart from the main effects, each
        named by its first member and listing all its two-factor members.
    """

    words: tuple[Word, ...]
    resolution: int | None
    orthogonal: bool
    aliases: dict[str, list[str]]
    chains: dict[str, list[str]]


def alias_structure(design: Design) -> AliasStructure:
    """The defining relation, resolution, orthogonality and aliases computed from the design's columns.

    Coding a level as a bit, b = (1 - x) / 2, a product of columns is the constant +1 (or -1) when the
    sum of their bit columns is 0 (or 1) in every row over GF(2). The words are therefore the null
    space of the bit matrix with a column of ones appended, enumerated from its basis.
    """
    matrix, names = design.matrix, design.factors
    k = len(names)
    bits = ((1 - matrix) / 2).astype(np.int64)
    augmented = np.concatenate([bits, np.ones((design.runs, 1), dtype=np.int64)], axis=1)
    basis = _gf2_null_space(augmented)
    if len(basis) > np.log2(MAX_DEFINING_WORDS):
        raise ValueError(
            f"design: the defining relation has 2^{len(basis)} words; at most {MAX_DEFINING_WORDS} "
            "are enumerated"
        )
    words = []
    for choice in itertools.product((0, 1), repeat=len(basis)):
        if not any(choice):
            continue
        vector = np.bitwise_xor.reduce([b for b, c in zip(basis, choice, strict=True) if c])
        members = tuple(int(i) for i in np.nonzero(vector[:k])[0])
        if members:
            words.append(Word(members, -1 if vector[k] else 1))
    words.sort(key=lambda w: (len(w.factors), w.factors))
    gram = matrix.T @ matrix
    orthogonal = bool(np.allclose(matrix.sum(axis=0), 0.0) and np.allclose(gram, design.runs * np.eye(k)))
    resolution = min((len(w.factors) for w in words), default=None)

    effects = [(i,) for i in range(k)] + list(itertools.combinations(range(k), 2))
    aliases = {}
    for effect in effects:
        found = []
        for word in words:
            alias = tuple(sorted(set(effect) ^ set(word.factors)))
            if 0 < len(alias) <= 3:
                found.append((len(alias), alias, word.sign))
        found.sort()
        aliases[_effect_name(names, effect)] = [
            ("+" if sign > 0 else "-") + _effect_name(names, alias) for _, alias, sign in found
        ]
    chains: dict[str, list[str]] = {}
    seen: set[tuple[int, ...]] = set()
    for pair in itertools.combinations(range(k), 2):
        if pair in seen:
            continue
        members = [pair]
        with_main = False
        for word in words:
            alias = tuple(sorted(set(pair) ^ set(word.factors)))
            if len(alias) == 1:
                with_main = True
            if len(alias) == 2:
                members.append(alias)
        seen.update(members)
        if not with_main:
            chains[_effect_name(names, pair)] = [_effect_name(names, m) for m in sorted(members)]
    return AliasStructure(tuple(words), resolution, orthogonal, aliases, chains)


def _interaction_column(design: Design, chain: str) -> np.ndarray:
    indices = [design.factors.index(name) for name in chain.split(":")]
    return _column(design.matrix, indices)


@dataclasses.dataclass(frozen=True)
class ResponseAnalysis:
    """The effects and ANOVA of one response (effects in the response's unit).

    Attributes
    ----------
    effects : main effects, high-level mean minus low-level mean (twice the coefficient).
    p_values : two-sided p-values of the main effects (t test of the coefficient).
    significant : the factors with p < ``alpha``, most significant first.
    interactions : the effect of each two-factor interaction alias chain, the mean response where its
        product column is +1 minus the mean where it is -1.
    interaction_p_values : p-values of the chains, when they are in the fitted model.
    residual_dof : degrees of freedom of the residual.
    pooled : whether the interaction chains were pooled into the residual.
    mean : the grand mean of the response.
    """

    effects: dict[str, float]
    p_values: dict[str, float]
    significant: list[str]
    interactions: dict[str, float]
    interaction_p_values: dict[str, float]
    residual_dof: int
    pooled: bool
    mean: float

    @property
    def most_significant(self) -> str:
        """The factor with the smallest p-value."""
        return min(self.p_values, key=self.p_values.__getitem__)


def analyse_response(
    design: Design, response: np.ndarray, structure: AliasStructure | None = None, alpha: float = ALPHA
) -> ResponseAnalysis:
    """Main effects, interaction chains and their ANOVA for one response of the design's trials.

    The model is y = b0 + sum_i b_i x_i + sum_c g_c x_c + e over the main-effect columns x_i and the
    product columns x_c of the two-factor interaction chains, fitted by ordinary least squares
    (statsmodels ``OLS``), with effects 2 b_i (2 g_c) and p-values from the t statistic of each
    coefficient on the residual's degrees of freedom. When that model leaves no residual degree of
    freedom (it is saturated, as every 2^(k-p) design of resolution IV whose chains fill the runs),
    the chains are left out and pooled into the residual, which then estimates the error from the
    interactions: a choice fixed before the data are seen (so the p-values are not biased by picking
    the small contrasts), conservative where interactions are large.

    Raises
    ------
    ValueError
        When even the main-effects model is saturated or rank deficient: there is no residual to test
        against.
    """
    import statsmodels.api as sm

    response = np.asarray(response, dtype=float)
    if response.shape != (design.runs,):
        raise ValueError(f"response: {response.shape} values for a design of {design.runs} trials")
    structure = structure if structure is not None else alias_structure(design)
    k = len(design.factors)
    chains = list(structure.chains)
    chain_columns = np.stack([_interaction_column(design, c) for c in chains], axis=1) if chains else None
    full = np.column_stack([np.ones(design.runs), design.matrix] + ([chain_columns] if chains else []))
    pooled = bool(chains) and (full.shape[1] >= design.runs or np.linalg.matrix_rank(full) < full.shape[1])
    X = np.column_stack([np.ones(design.runs), design.matrix]) if pooled else full
    if X.shape[1] >= design.runs or np.linalg.matrix_rank(X) < X.shape[1]:
        raise ValueError(
            f"design: {design.runs} trials leave no residual degree of freedom for {k} main effects; "
            "a two-level ANOVA needs more trials than factors plus one"
        )
    fit = sm.OLS(response, X).fit()
    effects = {name: 2.0 * float(fit.params[1 + i]) for i, name in enumerate(design.factors)}
    p_values = {name: float(fit.pvalues[1 + i]) for i, name in enumerate(design.factors)}
    interactions = {}
    for j, chain in enumerate(chains):
        column = chain_columns[:, j]
        interactions[chain] = float(response[column > 0].mean() - response[column < 0].mean())
    interaction_p_values = (
        {} if pooled else {chain: float(fit.pvalues[1 + k + j]) for j, chain in enumerate(chains)}
    )
    significant = sorted((f for f, p in p_values.items() if p < alpha), key=p_values.__getitem__)
    return ResponseAnalysis(
        effects=effects,
        p_values=p_values,
        significant=significant,
        interactions=interactions,
        interaction_p_values=interaction_p_values,
        residual_dof=round(float(fit.df_resid)),
        pooled=bool(pooled),
        mean=float(response.mean()),
    )


def analyse_design(
    design: Design, responses: Mapping[str, np.ndarray], alpha: float = ALPHA
) -> dict[str, ResponseAnalysis]:
    """:func:`analyse_response` for each named response, sharing the design's alias structure."""
    structure = alias_structure(design)
    return {name: analyse_response(design, y, structure, alpha) for name, y in responses.items()}
