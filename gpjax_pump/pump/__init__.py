"""The pump as data: schema of the pump file, frozen Modules, loader and reference pumps, and the
closed-form gear relations (:mod:`.involute`) that check a pump before any geometry is built."""
