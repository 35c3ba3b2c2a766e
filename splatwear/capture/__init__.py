"""splatwear.capture"""
