"""LaTeX escaping of table cells and caption names: every special character escaped, deliberate LaTeX kept."""

import pandas as pd
import pytest

from qcsa.descriptors.registry import BUILTINS
from qcsa.policies import CATALOGUE
from qcsa.report.funnel import funnel_caption
from qcsa.report.tables import Column, escape_latex, latex_table

AWKWARD = "a_b$c{d}~^"
AWKWARD_ESCAPED = r"a\_b\$c\{d\}\textasciitilde{}\textasciicircum{}"


def lint_latex(text: str) -> list[str]:
    """Problems that stop or garble LaTeX: unbalanced braces, an open math shift, ``^``/``_`` outside math, a bare
    ``#`` or a ``%`` other than a whole-line comment.

    A backslash escapes the character after it (``\\$``, ``\\{``); ``&`` is the column separator and not checked."""
    text = "\n".join(line for line in text.splitlines() if not line.startswith("%"))
    problems, depth, in_math, i = [], 0, False, 0
    while i < len(text):
        char = text[i]
        if char == "\\":
            i += 2
            continue
        if char == "{":
            depth += 1
        elif char == "}":
            depth -= 1
            if depth < 0:
                problems.append(f"unmatched }} at {i}")
                depth = 0
        elif char == "$":
            in_math = not in_math
        elif char in "#%":
            problems.append(f"bare {char} at {i}")
        elif char in "^_" and not in_math:
            problems.append(f"{char} outside math at {i}")
        i += 1
    if depth:
        problems.append(f"{depth} unclosed {{")
    if in_math:
        problems.append("unclosed $")
    return problems


@pytest.mark.parametrize(
    ("char", "escaped"),
    [
        ("\\", r"\textbackslash{}"),
        ("&", r"\&"),
        ("%", r"\%"),
        ("$", r"\$"),
        ("#", r"\#"),
        ("_", r"\_"),
        ("{", r"\{"),
        ("}", r"\}"),
        ("~", r"\textasciitilde{}"),
        ("^", r"\textasciicircum{}"),
    ],
)
def test_each_special_character_is_escaped(char, escaped):
    assert escape_latex(f"x{char}y") == f"x{escaped}y"


def test_escaping_is_one_pass():
    # Sequential replacement would escape the braces of \textbackslash{} or the backslash of \{.
    assert escape_latex("\\{") == r"\textbackslash{}\{"
    assert escape_latex("}\\") == r"\}\textbackslash{}"
    assert lint_latex(escape_latex("\\{}$^_#%~&")) == []


def test_awkward_descriptor_name_in_cells_and_caption():
    rows = pd.DataFrame({"descriptor": [AWKWARD, "scan_context_pp"], "P": [0.5, float("nan")]})
    columns = [Column("descriptor", "Descriptor", "l"), Column("P", "$P$", fmt="{:.3f}")]
    caption = funnel_caption(AWKWARD, 0.3, 2.0)
    tex = latex_table(rows, columns, caption, "tab:awkward")

    assert f"{AWKWARD_ESCAPED} & 0.500 \\\\" in tex.splitlines()
    assert r"scan\_context\_pp & -- \\" in tex.splitlines()
    assert f"Admission funnel on {AWKWARD_ESCAPED}, " in tex
    # The caption's own math and the LaTeX header stay as written.
    assert r"(QCSA at $\delta=0.3$, the main horizon" in tex
    assert "Descriptor & $P$ \\\\" in tex.splitlines()
    assert AWKWARD not in tex
    assert lint_latex(tex) == []


def test_unescaped_awkward_name_is_caught_by_the_lint():
    # The lint is the test's evidence that the table compiles: it must reject the name written raw.
    assert lint_latex(rf"\caption{{on {AWKWARD}, $\delta=0.3$}}") != []


def test_default_names_escape_as_before(default_config):
    # The default run's names hold letters, digits, underscores (and the labels' + - and spaces), so the tracked
    # tables are unchanged: only the underscore is escaped, as it always was.
    names = [
        default_config["dataset"],
        *default_config["sequences"],
        *default_config["training_sequences"],
        *default_config["descriptors"],
        *(family.label for family in BUILTINS.values()),
        *(entry.label_in(view) for entry in CATALOGUE.values() for view in ("", *entry.labels)),
    ]
    for name in names:
        assert escape_latex(name) == name.replace("_", r"\_")
