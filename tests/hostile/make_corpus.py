"""Write the hostile netlist corpus (``*.toml`` next to this file).

Each file starts with comment lines that say what must happen:

``# expect: N``      exit status of ``lgraph`` (2: refused as bad input, 0: a correct result)
``# command: ...``   the subcommand and its options after the file (default ``equations``)
``# message: ...``   a text the output must contain (stderr for exit 2, stdout for exit 0);
                     several lines allowed

``{PWNED}`` in a file stands for the path of a marker file that payloads try to create; the
test replaces it with a path in a temporary folder and checks that the file does not exist.

The cases are in ``cases_payloads.py``, ``cases_files.py`` and ``cases_limits.py`` (each adds
to ``corpus.CASES`` when imported). Run ``python tests/hostile/make_corpus.py`` to rewrite the
corpus after changing a case.
"""

from __future__ import annotations

import cases_files  # noqa: F401  (each cases_* module fills CASES when imported)
import cases_limits  # noqa: F401
import cases_payloads  # noqa: F401
from corpus import CASES, HERE

#: Cases whose text is too large to keep as a file (the test generates them).
LARGE = 20_000
NOT_UTF8 = b"# expect: 2\n# command: equations\n# message: not UTF-8\nname = \"\xff\xfe\"\n"


def text(name: str) -> bytes:
    """The netlist file of case ``name`` (header comments and body) as bytes."""
    if name == "not_utf8":
        return NOT_UTF8
    body, expect, messages, command = CASES[name]
    head = [f"# expect: {expect}", f"# command: {command}"]
    head += [f"# message: {m}" for m in messages]
    return ("\n".join(head) + "\n" + body).encode("utf-8")


def names() -> list[str]:
    """Every case name (the non-UTF-8 file included)."""
    return [*CASES, "not_utf8"]


def main() -> None:
    for old in HERE.glob("*.toml"):
        old.unlink()
    kept = 0
    for name in names():
        data = text(name)
        if len(data) <= LARGE:
            (HERE / f"{name}.toml").write_bytes(data)
            kept += 1
    print(f"{len(names())} cases, {kept} written as files to {HERE} (larger ones are generated "
          "by the test)")


if __name__ == "__main__":
    main()
