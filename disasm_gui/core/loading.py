"""Loading a product file the way every front end does (CLI, app, document).

``product.productfile`` reads the YAML and applies the SPEC §1 rules; what only loading the
arm shows (a tip frame the URDF lacks, a home of the wrong length, a URDF Pinocchio cannot
read) needs the servo's robot loader, which the product package may not import. This module
composes the two, so a bad robot is a located problem of ``disasm validate`` and of opening
a file in the app. Likewise whether a mesh file can be read needs the geometry package
(``geometry.checks.mesh_problems``).
"""

from __future__ import annotations

from .geometry.checks import mesh_problems
from .product import productfile
from .servo.urdfcheck import robot_problems  # Pinocchio only for URDFs not bundled

CHECKS = (robot_problems, mesh_problems)


def read_product(text, file=None, base_dir=None):
    """Text → (Product or None, every problem located). Never raises."""
    return productfile.read_product(text, file, base_dir, CHECKS)


def product_from_text(text, source=None, base_dir=None):
    """Parse and validate (arm included); raise ProductError listing every problem."""
    return productfile.product_from_text(text, source, base_dir, CHECKS)


def load_product(path):
    """Load and validate a product file (arm included); raise ProductError on failure."""
    return productfile.load_product(path, CHECKS)


def check_file(path):
    """Every problem of a product file, arm included (empty list when it is valid)."""
    return productfile.check_file(path, CHECKS)
