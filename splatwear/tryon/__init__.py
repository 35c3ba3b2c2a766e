"""splatwear.tryon"""
