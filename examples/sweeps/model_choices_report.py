"""The tables and the figure of the model-choice sensitivity study, from its store.

    aeroplate sweep examples/sweeps/model_choices.toml --out model_choices.zarr
    python examples/sweeps/model_choices_report.py model_choices.zarr --out report

writes report/model_choices.md (the headline table and every stability boundary, with the
configuration, the package version and the store they come from) and
report/model_choices.png (the figure of docs/model-choices.md).  Works the same on a store of
examples/sweeps/model_choices_study.toml, the study in the study configuration.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from aeroplate.plots.sweeps import model_choices_figure
from aeroplate.sweeps.model_choices import boundary_table, headline_table, read_model_choices


def main(argv=None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("store", help="the zarr store written by aeroplate sweep")
    p.add_argument("--out", required=True, help="folder for model_choices.md and .png")
    p.add_argument("--name", default="model_choices", help="file name stem (default: %(default)s)")
    args = p.parse_args(argv)
    mc = read_model_choices(args.store)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    text = (f"Model-choice sensitivity: {mc.configuration}. Store {mc.store}, written by "
            f"aeroplate {mc.package_version}.\n\n" + headline_table(mc)
            + "\nEvery stability boundary ('on' onset, 'off' recovery; "
            + ("artifacts as classified by the scan" if mc.classified else "not classified")
            + "):\n\n" + boundary_table(mc))
    (out / f"{args.name}.md").write_text(text)
    model_choices_figure(mc, out / f"{args.name}.png")
    print(f"wrote {out / (args.name + '.md')} and {out / (args.name + '.png')}")


if __name__ == "__main__":
    main()
