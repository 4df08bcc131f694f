"""README.md and docs/: the README stays a landing page (at most 160 lines), and every
relative link of README.md, data/README.md and docs/*.md reaches an existing file, and,
with an #anchor, a heading of that file (GitHub's slugs).

usage: links_test.py SOURCE_DIR
"""
import pathlib
import re
import sys

MAX_README_LINES = 160
LINK = re.compile(r"\[[^\]]*\]\(([^)\s]+)\)")


def slug(heading):
    text = re.sub(r"[^\w\- ]", "", heading.strip().lower())
    return text.replace(" ", "-")


def anchors(page):
    return {slug(line.lstrip("#")) for line in page.read_text(encoding="utf-8").splitlines()
            if line.startswith("#")}


def broken_links(page, root):
    for target in LINK.findall(page.read_text(encoding="utf-8")):
        if re.match(r"[a-z]+:", target):
            continue
        path, _, anchor = target.partition("#")
        file = (page.parent / path).resolve() if path else page
        if not file.exists():
            yield f"{page.relative_to(root)}: link to {target}: no file {path}"
        elif anchor and file.suffix == ".md" and anchor not in anchors(file):
            yield f"{page.relative_to(root)}: link to {target}: no heading '{anchor}' in {path or page.name}"


def main(root):
    failures = []
    readme = root / "README.md"
    lines = len(readme.read_text(encoding="utf-8").splitlines())
    if lines > MAX_README_LINES:
        failures.append(f"README.md: {lines} lines, more than {MAX_README_LINES}")
    for page in [readme, root / "data" / "README.md", *sorted((root / "docs").glob("*.md"))]:
        failures.extend(broken_links(page, root))
    for failure in failures:
        print(failure, file=sys.stderr)
    print(f"links_test: README.md {lines} lines; {len(failures)} problem(s)")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(pathlib.Path(sys.argv[1]).resolve()))
