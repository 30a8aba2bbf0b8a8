"""mkdocs hook: one API reference page per public package, generated at build time from the
packages' own ``__all__``, so a public name added or moved is in the reference without an edit
here and the reference cannot drift from the code.

A package's public names are lazy (``aerotow._lazy``): griffe reads source statically and cannot
follow them, so each name is documented at the module that defines it, under its public heading.
"""

from __future__ import annotations

import importlib

from mkdocs.structure.files import File

#: (package, page title) in the order of the layers, lowest first.
PACKAGES = (
    ("aerotow", "aerotow"),
    ("aerotow.model", "model"),
    ("aerotow.statics", "statics"),
    ("aerotow.vehicle", "vehicle"),
    ("aerotow.control", "control"),
    ("aerotow.sim", "sim"),
    ("aerotow.plan", "plan"),
    ("aerotow.campaign", "campaign"),
    ("aerotow.envs", "envs"),
    ("aerotow.report", "report"),
)


def public_names(package: str) -> list[tuple[str, str]]:
    """(public name, defining module) for every name of ``package.__all__``: a class's or a
    function's own ``__module__`` (a package may re-export another's lazy name), else the module
    the package's lazy table names."""
    pkg = importlib.import_module(package)
    exports = getattr(pkg, "_EXPORTS", {})
    out = []
    for name in pkg.__all__:
        obj = getattr(pkg, name)
        module = getattr(obj, "__module__", None) if callable(obj) else None
        if not (module or "").startswith("aerotow"):
            module = exports.get(name, package)
        out.append((name, module))
    return out


def home(module: str, packages: list[str]) -> str:
    """The package whose page documents a name defined in ``module``: the deepest listed
    package that contains it (``aerotow`` for ``aerotow.errors``)."""
    owners = [p for p in packages if module == p or module.startswith(p + ".")]
    return max(owners, key=len)


def page_uri(package: str) -> str:
    return "reference/" + ("index" if package == "aerotow" else package.split(".")[-1]) + ".md"


def page(package: str, packages: list[str]) -> str:
    """The reference page of ``package``: each public name documented where it is defined, or a
    link to the page that documents it (a name several packages re-export is documented once)."""
    pkg = importlib.import_module(package)
    doc = (pkg.__doc__ or "").strip()
    lines = [f"# `{package}`", "", doc, ""]
    for name, module in public_names(package):
        owner = home(module, packages)
        public = f"{package}.{name}"
        if owner == package:
            # the heading reads as the public name; its anchor is the defining path
            lines += [
                f"::: {module}.{name}",
                "    options:",
                "      show_root_heading: true",
                f'      heading: "{public}"',
                f'      toc_label: "{name}"',
                "      heading_level: 2",
                "",
            ]
        else:
            target = page_uri(owner).removeprefix("reference/")
            lines += [
                f"## `{public}`",
                "",
                f"Re-exported: documented in [`{owner}`]({target}#{module}.{name}).",
                "",
            ]
    return "\n".join(lines)


def available() -> list[tuple[str, str]]:
    out = []
    for package, title in PACKAGES:
        try:
            importlib.import_module(package)
        except ImportError:
            continue
        out.append((package, title))
    return out


def on_files(files, config):
    packages = [package for package, _ in available()]
    for package in packages:
        files.append(File.generated(config, page_uri(package), content=page(package, packages)))
    return files
