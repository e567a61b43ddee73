"""The README and the pages of docs/ as a reader meets them: every Python block of the README runs
as written (issue 16: the first one named variables it never defined), the set-up section shows
the two commands, every relative link and its #anchor resolves, docs/README.md lists every page,
and the crate graph is the one the manifests draw (issue 24, item 5)."""

import os
import pathlib
import re
import shutil
import subprocess
import sys
import unicodedata

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
#: The pages a reader follows links between: the README and every Markdown page of docs/.
PAGES = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]


def _blocks():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    return re.findall(r"```python\n(.*?)```", text, flags=re.S)


def test_readme_has_python_blocks():
    assert _blocks(), "the README shows no Python example"


def test_readme_python_blocks_run():
    for i, code in enumerate(_blocks()):
        namespace = {"__name__": f"readme_block_{i}"}
        exec(compile(code, f"README.md python block {i}", "exec"), namespace)


def _section(text: str, heading: str) -> str:
    """The body of the `## heading` section, up to the next `## `."""
    parts = re.split(r"^## (.+)$", text, flags=re.M)
    bodies = {parts[i].strip(): parts[i + 1] for i in range(1, len(parts) - 1, 2)}
    assert heading in bodies, f"no '## {heading}' in {sorted(bodies)}"
    return bodies[heading]


def test_readme_set_up_is_the_main_job_then_the_tests():
    setup = _section((ROOT / "README.md").read_text(encoding="utf-8"), "Set-up on a fresh machine (two commands)")
    commands = [b.strip() for b in re.findall(r"```sh\n(.*?)```", setup, flags=re.S)]
    assert commands == [
        "cargo run --release -p sins-cli --bin sins",
        'rustup target add thumbv7em-none-eabihf && pip install ".[test]" && bash scripts/test.sh',
    ], commands
    assert setup.index("**The main job**") < setup.index(commands[0])
    for needed in ("rustup", "C compiler", "Python ≥ 3.9", "venv", "cargo install --locked --path crates/sins-cli",
                   'pip install ".[plots]"'):
        assert needed in setup, needed


def _slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, markup and punctuation dropped, spaces → '-'."""
    text = re.sub(r"[`*]|\[([^\]]*)\]\([^)]*\)", lambda m: m.group(1) or "", heading.strip()).lower()
    keep = (c for c in text if c in " -_" or unicodedata.category(c)[0] in "LN")
    return "".join(keep).replace(" ", "-")


def _anchors(page: pathlib.Path) -> set:
    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)
    return {_slug(h) for h in re.findall(r"^#{1,6} (.+)$", text, flags=re.M)}


def _links(page: pathlib.Path):
    """(target, anchor) of every Markdown link or image outside code blocks and spans."""
    text = re.sub(r"```.*?```", "", page.read_text(encoding="utf-8"), flags=re.S)
    # Left to right, a link (its text may hold a code span) or a code span (which holds no link).
    for m in re.finditer(r"\[[^\]\n]*\]\(([^)\s]+)\)|`[^`\n]*`", text):
        target = m.group(1)
        if target is None or re.match(r"[a-z]+:", target):
            continue
        path, _, anchor = target.partition("#")
        yield target, (page.parent / path).resolve() if path else page, anchor


def test_slug_is_githubs():
    assert _slug("With noise: the estimator at the Cramér–Rao bound") == "with-noise-the-estimator-at-the-cramérrao-bound"
    assert _slug("Alignment on a disturbed base (`sins_core::align`)") == "alignment-on-a-disturbed-base-sins_corealign"
    assert _slug("The paper's experiment") == "the-papers-experiment"


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_links_resolve(page):
    links = list(_links(page))
    if page.name == "README.md" and page.parent == ROOT:
        assert len(links) >= 8, "the README links its docs pages"
    for target, path, anchor in links:
        assert path.exists(), f"{page.relative_to(ROOT)}: {target} does not exist"
        if anchor:
            assert path.suffix == ".md", f"{page.relative_to(ROOT)}: {target}"
            assert anchor in _anchors(path), f"{page.relative_to(ROOT)}: no heading for #{anchor} in {path.name}"


def test_readme_links_every_docs_page_of_the_lab_report():
    linked = {path for _, path, _ in _links(ROOT / "README.md")}
    for name in ("results.md", "plan.md", "performance.md", "development.md", "README.md", "crates.svg"):
        assert (DOCS / name).resolve() in linked, f"the README does not link docs/{name}"


def test_docs_index_lists_every_page():
    linked = {path for _, path, _ in _links(DOCS / "README.md")}
    pages = [p for p in DOCS.iterdir() if p.is_file() and p.name != "README.md"]
    pages += list((DOCS / "schemas").glob("*.json"))
    missing = [str(p.relative_to(DOCS)) for p in pages if p.resolve() not in linked]
    assert not missing, f"docs/README.md does not list {missing}"


def test_crate_graph_is_current():
    if shutil.which("cargo") is None:
        if os.environ.get("CI") == "true":
            pytest.fail("cargo is missing (CI=true)")
        pytest.skip("cargo not found")
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "crate_graph.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
