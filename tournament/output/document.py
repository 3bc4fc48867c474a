"""A report written once as blocks and saved twice: Markdown beside its images, and one
self-contained HTML page with the images embedded."""

from __future__ import annotations

import base64
import html
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

_CSS = """
body { font-family: system-ui, sans-serif; max-width: 72rem; margin: 2rem auto; padding: 0 1rem;
       color: #222; line-height: 1.45; }
table { border-collapse: collapse; margin: 0.8rem 0 1.4rem; font-size: 0.85rem; }
th, td { border: 1px solid #ccc; padding: 0.25rem 0.5rem; text-align: left; vertical-align: top; }
th { background: #f2f2f2; }
img { max-width: 100%; border: 1px solid #ddd; margin: 0.4rem 0; }
figure { margin: 1rem 0 1.6rem; }
figcaption { font-size: 0.85rem; color: #555; }
pre { background: #f6f6f6; padding: 0.6rem; overflow-x: auto; font-size: 0.8rem; }
code { font-size: 0.85rem; }
"""


@dataclass
class Document:
    """Headings, paragraphs, tables, figures and code, in order."""

    title: str
    blocks: list[tuple[str, Any]] = field(default_factory=list)
    head: list[str] = field(default_factory=list)
    """HTML put once in the page's head (the scripts and styles of embedded blocks)."""

    def heading(self, text: str, level: int = 2) -> None:
        """A section heading."""
        self.blocks.append(("heading", (level, text)))

    def paragraph(self, text: str) -> None:
        """A paragraph of plain text (Markdown emphasis is kept as is)."""
        self.blocks.append(("paragraph", text))

    def table(self, headers: list[str], rows: list[list[Any]]) -> None:
        """A table of cells (converted with str)."""
        self.blocks.append(("table", (headers, [[str(c) for c in r] for r in rows])))

    def figure(self, path: Path, caption: str) -> None:
        """An image file with a caption."""
        self.blocks.append(("figure", (Path(path), caption)))

    def embed(self, markup: str, markdown: str, head: str = "") -> None:
        """A block of trusted HTML for the page (``head`` added to the page once) and the
        text the Markdown shows in its place."""
        if head and head not in self.head:
            self.head.append(head)
        self.blocks.append(("embed", (markup, markdown)))

    def code(self, text: str, language: str = "") -> None:
        """Preformatted text."""
        self.blocks.append(("code", (language, text)))

    def markdown(self, base: Path) -> str:
        """The document as Markdown, image paths relative to ``base``."""
        out = [f"# {self.title}", ""]
        for kind, value in self.blocks:
            if kind == "heading":
                level, text = value
                out += ["#" * level + " " + text, ""]
            elif kind == "paragraph":
                out += [value, ""]
            elif kind == "table":
                headers, rows = value
                out.append("| " + " | ".join(_md_cell(h) for h in headers) + " |")
                out.append("|" + "---|" * len(headers))
                out += ["| " + " | ".join(_md_cell(c) for c in r) + " |" for r in rows]
                out.append("")
            elif kind == "figure":
                path, caption = value
                out += [f"![{caption}]({path.relative_to(base).as_posix()})", "",
                        f"*{caption}*", ""]
            elif kind == "code":
                language, text = value
                out += [f"```{language}", text.rstrip(), "```", ""]
            elif kind == "embed" and value[1]:
                out += [value[1], ""]
        return "\n".join(out)

    def html(self) -> str:
        """The document as one self-contained HTML page."""
        out = ["<!DOCTYPE html>", "<html lang='en'><head><meta charset='utf-8'>",
               f"<title>{html.escape(self.title)}</title><style>{_CSS}</style>",
               *self.head, "</head><body>",
               f"<h1>{html.escape(self.title)}</h1>"]
        for kind, value in self.blocks:
            if kind == "heading":
                level, text = value
                out.append(f"<h{level}>{html.escape(text)}</h{level}>")
            elif kind == "paragraph":
                out.append(f"<p>{_inline(value)}</p>")
            elif kind == "table":
                headers, rows = value
                head = "".join(f"<th>{_inline(h)}</th>" for h in headers)
                body = "".join("<tr>" + "".join(f"<td>{_inline(c)}</td>" for c in r) + "</tr>"
                               for r in rows)
                out.append(f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>")
            elif kind == "figure":
                path, caption = value
                data = base64.b64encode(path.read_bytes()).decode()
                out.append(f"<figure><img src='data:image/png;base64,{data}' "
                           f"alt='{html.escape(caption)}'><figcaption>{html.escape(caption)}"
                           "</figcaption></figure>")
            elif kind == "code":
                out.append(f"<pre><code>{html.escape(value[1])}</code></pre>")
            elif kind == "embed":
                out.append(value[0])
        out.append("</body></html>")
        return "\n".join(out)

    def write(self, directory: Path, html_name: str = "index.html") -> tuple[Path, Path]:
        """Write ``report.md`` and the HTML page (``index.html`` unless told) into ``directory``."""
        directory.mkdir(parents=True, exist_ok=True)
        md = directory / "report.md"
        md.write_text(self.markdown(directory), encoding="utf-8")
        page = directory / html_name
        page.write_text(self.html(), encoding="utf-8")
        return md, page


def _md_cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", "<br>")


def _inline(text: str) -> str:
    """Escape, then render `code` and *emphasis* the way the Markdown shows them."""
    import re

    out = html.escape(str(text)).replace("\n", "<br>")
    out = re.sub(r"`([^`]+)`", r"<code>\1</code>", out)
    out = re.sub(r"\*\*([^*]+)\*\*", r"<strong>\1</strong>", out)
    return re.sub(r"(?<!\*)\*([^*]+)\*(?!\*)", r"<em>\1</em>", out)
