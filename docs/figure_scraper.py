"""The gallery's image scraper for mol_drum's figures.

mol_drum draws on bare matplotlib Figures, never through pyplot (so that it leaves a
caller's backend alone), and sphinx-gallery's own scraper only sees pyplot's figures. This
one takes the Figures that an example's namespace holds after each code block.
"""

from sphinx_gallery.scrapers import figure_rst


class FigureScraper:
    def __repr__(self):                   # stable, so that the gallery is not rebuilt for it
        return "FigureScraper()"

    def __call__(self, block, block_vars, gallery_conf, **kwargs):
        from matplotlib.figure import Figure

        figures = [v for v in block_vars["example_globals"].values()
                   if isinstance(v, Figure) and not getattr(v, "_in_gallery", False)]
        paths = []
        for figure, path in zip(figures, block_vars["image_path_iterator"]):
            figure.savefig(path, dpi=80)
            figure._in_gallery = True       # drawn once, although later blocks still hold it
            paths.append(path)
        return figure_rst(paths, gallery_conf["src_dir"])


def _get_sg_image_scraper():
    return FigureScraper()
