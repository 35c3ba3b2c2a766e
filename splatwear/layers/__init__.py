"""splatwear.layers"""
