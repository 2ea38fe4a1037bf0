"""No function of the package above cyclomatic complexity 25 (radon), the limit issue 19 set."""

from pathlib import Path

from radon import complexity as radon_complexity

SRC = Path(__file__).resolve().parents[1] / "src" / "turbotrack"
LIMIT = 25


def _blocks():
    for path in sorted(SRC.rglob("*.py")):
        for block in radon_complexity.cc_visit(path.read_text(encoding="utf-8")):
            yield path.relative_to(SRC), block
            for inner in (*getattr(block, "methods", ()), *getattr(block, "closures", ())):
                yield path.relative_to(SRC), inner


def test_no_function_above_the_limit():
    over = [
        f"{path}:{b.lineno} {getattr(b, 'fullname', b.name)} = {b.complexity}"
        for path, b in _blocks()
        if b.complexity > LIMIT
    ]
    assert not over, "functions above cyclomatic complexity 25:\n" + "\n".join(over)


def test_the_check_sees_a_complex_function():
    branches = "\n".join(f"    if x == {i}:\n        return {i}" for i in range(LIMIT + 1))
    blocks = radon_complexity.cc_visit(f"def f(x):\n{branches}\n    return -1\n")
    assert blocks[0].complexity > LIMIT
