"""splatwear.body"""
