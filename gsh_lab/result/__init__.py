"""Result stage: HDF5 files (:mod:`.hdf5`) and standard plots (:mod:`.plot`)."""
