"""splatwear.garment"""

from splatwear.garment.binding import Binding, bind_gaussians

__all__ = ["Binding", "bind_gaussians"]
