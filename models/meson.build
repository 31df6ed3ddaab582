if espeak_dep.found()
  make_model = executable('make-model', 'make-model.cpp', dependencies : [corpus_dep])
  default_model = custom_target('default-model',
    input : 'default.recipe',
    output : 'default.sfm',
    command : [make_model, '@INPUT@', '-o', '@OUTPUT@'],
    build_by_default : true,
    install : true,
    install_dir : get_option('datadir') / 'speechface')
endif
