"""Importers: build a layout from an instrument's own tables.

- :func:`import_sdss_v`: the SDSS-V wok (sdss-kaiju's positioner, wok and fiducial tables).
- :func:`import_csv`: any two-arm instrument from a robots CSV and a fiducials CSV.

See ``docs/instruments.md``.
"""

from astrobot_mnf.layout.importers.csv_generic import import_csv
from astrobot_mnf.layout.importers.sdss_v import import_sdss_v

__all__ = ["import_csv", "import_sdss_v"]
