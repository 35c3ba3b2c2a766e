"""splatwear.garment"""
