"""Building blocks of tools/build_generic_head.py (not an installed package: the script
puts tools/ on sys.path).  Data flow: mhobj (read) -> head_cut / eyeballs / neutral, lids,
lips (parts) -> anatomy, fp_face, fp_head, regions, hair (assemble) -> scene_build,
texture, outputs -> renders."""
