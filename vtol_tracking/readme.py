"""The README's generated tables: parameters and topics, from the one table of each.

    python -m vtol_tracking.readme            # rewrite the marked blocks of README.md
    python -m vtol_tracking.readme --check    # exit 1 if README.md differs

A block is delimited by ``<!-- <name>:begin -->`` and ``<!-- <name>:end -->`` lines;
``test/test_readme.py`` keeps README.md equal to what this module generates.
"""

from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path


def tables() -> dict:
    """{'parameters': markdown, 'topics': markdown}."""
    from .ros import params, topics

    return {
        'parameters': params.markdown_table(params.parameter_table()),
        'topics': topics.markdown_table(),
    }


def render(text: str, blocks: dict | None = None) -> str:
    """``text`` with every marked block replaced by its generated table."""
    blocks = tables() if blocks is None else blocks
    for name, body in blocks.items():
        pat = re.compile(rf'(<!-- {name}:begin -->\n).*?(\n<!-- {name}:end -->)', re.S)
        if not pat.search(text):
            raise ValueError(f'README has no <!-- {name}:begin --> ... <!-- {name}:end --> block')
        text = pat.sub(lambda m: m.group(1) + body + m.group(2), text)
    return text


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog='python -m vtol_tracking.readme', description=__doc__)
    ap.add_argument('--check', action='store_true', help='only check; exit 1 if it differs')
    ap.add_argument('path', nargs='?', default='README.md')
    a = ap.parse_args(argv)
    path = Path(a.path)
    old = path.read_text()
    new = render(old)
    if a.check:
        return 0 if new == old else 1
    if new != old:
        path.write_text(new)
    return 0


if __name__ == '__main__':
    sys.exit(main())
