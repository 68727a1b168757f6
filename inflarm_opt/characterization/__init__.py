"""characterization"""
