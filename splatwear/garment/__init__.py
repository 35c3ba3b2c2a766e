"""splatwear.garment: the garment asset format, procedural garments, imported meshes and the sample wardrobe."""

from splatwear.garment.asset import FORMAT_VERSION, Garment, load_garment, save_garment, validate_garment
from splatwear.garment.binding import Binding, bind_gaussians
from splatwear.garment.body_gaussians import body_gaussians, make_body_gaussians
from splatwear.garment.kinds import KINDS, GarmentKind, garment_kind
from splatwear.garment.importer import IMPORT_KINDS, ImportReport, import_garment
from splatwear.garment.mesh_io import SourceMesh, read_garment_mesh
from splatwear.garment.procedural import KIND_SHAPES, make_garment
from splatwear.garment.repair import Repairs, repair_mesh
from splatwear.garment.sampling import poisson_disc_sample
from splatwear.garment.textures import PATTERNS, Pattern
from splatwear.garment.wardrobe import WARDROBE, resolve_garment, sample_wardrobe

__all__ = [
    "Binding",
    "bind_gaussians",
    "Garment",
    "FORMAT_VERSION",
    "load_garment",
    "save_garment",
    "validate_garment",
    "make_garment",
    "KIND_SHAPES",
    "KINDS",
    "GarmentKind",
    "garment_kind",
    "import_garment",
    "ImportReport",
    "IMPORT_KINDS",
    "read_garment_mesh",
    "SourceMesh",
    "Repairs",
    "repair_mesh",
    "Pattern",
    "PATTERNS",
    "poisson_disc_sample",
    "make_body_gaussians",
    "body_gaussians",
    "WARDROBE",
    "sample_wardrobe",
    "resolve_garment",
]
