"""The pipeline's own figures in the documentation: ``pipeline-figure``.

From MyST::

    ```{pipeline-figure} fig_CL_40m fig_CL_12m
    Caption (Markdown): the first paragraph is the caption, the rest the legend.
    ```

Without a body the caption is the figure's report caption, ``workflow/report/<name>.rst`` of
its first name (reStructuredText, what ``snakemake --report`` shows): one text for both.

The arguments are figure names, ``results/figures/<name>.png``, the first the paper
configuration's, the others the same kind of figure under another name (the small profile's);
the first that exists is shown. The figures are read from ``pipeline_figures_dir`` (default: the
``LGSWFS_FIGURES`` environment variable, else ``<repo>/results/figures``), copied into
``docs/_figures/`` (git-ignored) and shown as a normal figure. Without any of them the caption is
shown with a note saying how to make the figure. Neither case warns, so that the docs build with
``-W`` before and after a run of the pipeline. Each page depends on the figure files it looks for,
so it is read again when one appears or changes.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

from docutils import nodes
from docutils.core import publish_doctree
from docutils.parsers.rst import directives
from sphinx.util.docutils import SphinxDirective

COPY_DIR = "_figures"  # inside the docs source directory; git-ignored


def figures_dir(app) -> Path:
    """Where the pipeline's figures are: the config value, else ``<repo>/results/figures``."""
    configured = app.config.pipeline_figures_dir
    if configured:
        return Path(configured).expanduser().resolve()
    return (Path(app.srcdir).parent / "results" / "figures").resolve()


class PipelineFigure(SphinxDirective):
    """A figure of the pipeline, or its caption and how to make it."""

    required_arguments = 1
    optional_arguments = 10
    has_content = True
    option_spec = {
        "name": directives.unchanged,
        "alt": directives.unchanged,
        "width": directives.length_or_percentage_or_unitless,
    }

    def run(self) -> list[nodes.Node]:
        names = self.arguments
        source_dir = figures_dir(self.env.app)
        found = None
        for name in names:
            path = source_dir / f"{name}.png"
            # a dependency that does not exist makes the page outdated on every build
            self.env.note_dependency(str(path))
            if found is None and path.is_file():
                found = (name, path)

        children = self._caption(names[0])

        if found is None:
            note = nodes.paragraph()
            emphasis = nodes.emphasis()
            emphasis += nodes.Text("(this figure is made by the pipeline: ")
            emphasis += nodes.literal(text=f"snakemake --cores 2 results/figures/{names[0]}.png")
            emphasis += nodes.Text("; run it, then rebuild the docs)")
            note += emphasis
            out = nodes.container(classes=["pipeline-figure-missing"])
            out.extend(children)
            out += note
            self.add_name(out)
            return [out]

        name, path = found
        copy_dir = Path(self.env.srcdir) / COPY_DIR
        copy_dir.mkdir(exist_ok=True)
        target = copy_dir / path.name
        if not target.is_file() or target.read_bytes() != path.read_bytes():
            shutil.copyfile(path, target)

        figure = nodes.figure(classes=["pipeline-figure"])
        image = nodes.image(uri=f"/{COPY_DIR}/{path.name}", alt=self.options.get("alt", name))
        if "width" in self.options:
            image["width"] = self.options["width"]
        figure += image
        if children and isinstance(children[0], nodes.paragraph):
            first = children.pop(0)
            caption = nodes.caption(first.rawsource, "", *first.children)
            caption.source, caption.line = first.source, first.line
            figure += caption
        legend = nodes.legend()
        legend.extend(children)
        if name != names[0]:
            shown = nodes.paragraph()
            shown += nodes.emphasis(text="Shown: ")
            shown += nodes.literal(text=f"results/figures/{name}.png")
            shown += nodes.emphasis(
                text=", the run's figure of this kind; the paper configuration's is "
            )
            shown += nodes.literal(text=f"{names[0]}.png")
            shown += nodes.emphasis(text=".")
            legend += shown
        if len(legend):
            figure += legend
        self.add_name(figure)
        return [figure]

    def _caption(self, name: str) -> list[nodes.Node]:
        """The directive's body, else the report caption of ``name`` (none if it has neither)."""
        if self.content:
            body = nodes.container()
            self.state.nested_parse(self.content, self.content_offset, body)
            return list(body.children)
        report = Path(self.env.srcdir).parent / "workflow" / "report" / f"{name}.rst"
        if not report.is_file():
            return []
        self.env.note_dependency(str(report))
        doctree = publish_doctree(
            report.read_text(encoding="utf-8"),
            source_path=str(report),
            settings_overrides={"report_level": 2, "halt_level": 2},
        )
        return list(doctree.children)


def setup(app):
    app.add_config_value(
        "pipeline_figures_dir", os.environ.get("LGSWFS_FIGURES", ""), "env", types=[str]
    )
    app.add_directive("pipeline-figure", PipelineFigure)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
