"""splatwear.sim"""
