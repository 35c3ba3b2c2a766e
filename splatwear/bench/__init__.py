"""splatwear.bench"""
