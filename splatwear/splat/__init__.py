"""splatwear.splat"""
