"""Parameters of the stability features (single- and multi-object placements).

Every length is in metres, in the world frame (Z up, gravity along -Z).
"""

from __future__ import annotations

from typing import Annotated

from pydantic import BaseModel, ConfigDict, Field


class StabilityConfig(BaseModel):
    """Parameters of the stability features; the defaults follow the paper where it says.

    Attributes:
        contact_fraction: share of the area points under the object kept as supporting
            contacts (the paper's "top 5%").
        min_contacts: the contact set has at least this many points (when that many exist).
        contact_tie_tol: every area point whose vertical gap is within this of the falling
            distance is also a contact, so a flat support is kept whole rather than an
            arbitrary 5% of tied points (our choice; the paper is silent on ties).
        column_radius: horizontal radius of the vertical column in which an area point
            "sees" object points above it (and an object point sees area points).
        penetration_tol: object points up to this far *below* an area point still count as
            above it (interpenetration then gives a negative falling distance).  Default 0:
            candidates are collision-free, and a tolerance would make a wall beside a vertical
            object (a pen in a holder) report a negative falling distance.
        no_contact_distance: falling distance reported when no area point lies under the
            object (the object would fall away); the COM distance is then its negative.
        cage_scale: the caging space is the object's box scaled by this (paper 1.6).
        cage_centre_scale: the centre zone is the object's box scaled by this (paper 1.05).
        min_half_extent: floor on the box half extents so flat objects keep a vertical zone.
        isotropy_ratio: if the minor/major variance ratio of the object's XY projection is
            above this, its principal axes are ill-defined and the area's are used instead.
        polar_nr, polar_ntheta: relative-height polar histogram cells (paper 4 x 4 single,
            1 x 4 multi).
        hist_nz, hist_nrho: z-radial histogram bins (paper 4 x 8 single, 9 x 9 multi).
        hist_ratio: include the object/area count ratio histogram (single only).
        hist_ratio_cap: the ratio is capped at this (paper 10).
        hist_normalise: divide both count histograms by the object's point count (off: the
            paper's raw counts).
        full_caging: include the 9 max heights and 12 directional distances (single only).
    """

    model_config = ConfigDict(extra="forbid")

    contact_fraction: Annotated[float, Field(gt=0.0, le=1.0)] = 0.05
    min_contacts: Annotated[int, Field(ge=1)] = 3
    contact_tie_tol: Annotated[float, Field(ge=0.0)] = 0.003
    column_radius: Annotated[float, Field(gt=0.0)] = 0.01
    penetration_tol: Annotated[float, Field(ge=0.0)] = 0.0
    no_contact_distance: float = 1.0
    cage_scale: Annotated[float, Field(gt=1.0)] = 1.6
    cage_centre_scale: Annotated[float, Field(gt=0.0)] = 1.05
    min_half_extent: Annotated[float, Field(gt=0.0)] = 0.002
    isotropy_ratio: Annotated[float, Field(gt=0.0, le=1.0)] = 0.95
    polar_nr: Annotated[int, Field(ge=1)] = 4
    polar_ntheta: Annotated[int, Field(ge=1)] = 4
    hist_nz: Annotated[int, Field(ge=3)] = 4
    hist_nrho: Annotated[int, Field(ge=3)] = 8
    hist_ratio: bool = True
    hist_ratio_cap: Annotated[float, Field(gt=0.0)] = 10.0
    hist_normalise: bool = False
    full_caging: bool = True

    def n_contact(self) -> int:
        """Number of supporting-contact features (12)."""
        return 12

    def n_caging(self) -> int:
        """Number of caging features (9 + 12 + nr * ntheta when full, else nr * ntheta)."""
        return (21 if self.full_caging else 0) + self.polar_nr * self.polar_ntheta

    def n_histogram(self) -> int:
        """Number of histogram features (2 or 3 histograms of nz * nrho bins)."""
        return (3 if self.hist_ratio else 2) * self.hist_nz * self.hist_nrho

    def families(self) -> dict[str, slice]:
        """Slices of the feature vector: contact, caging, histogram."""
        a, b, c = self.n_contact(), self.n_caging(), self.n_histogram()
        return {"contact": slice(0, a), "caging": slice(a, a + b), "histogram": slice(a + b, a + b + c)}

    def n_features(self) -> int:
        """Length of the feature vector."""
        return self.n_contact() + self.n_caging() + self.n_histogram()


SINGLE_CONFIG = StabilityConfig()
"""The paper's single-object setting: 12 + 37 + 96 = 145 features."""

MULTI_CONFIG = StabilityConfig(polar_nr=1, polar_ntheta=4, hist_nz=9, hist_nrho=9, hist_ratio=False,
                               full_caging=False)
"""The paper's multi-object setting: 12 + 4 + 162 = 178 features."""
