model: anny
