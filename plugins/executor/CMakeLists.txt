# Three executor plugins from one source: the closed-loop strategies of core/execution.
function(cranio_executor target name strategy description)
  cranio_add_plugin(${target} SOURCES executor_plugin.cc OUTPUT_DIRECTORY ${CRANIO_PLUGIN_OUTPUT_DIR})
  target_link_libraries(${target} PRIVATE cranio::core)
  target_compile_options(${target} PRIVATE ${CRANIO_WARNINGS})
  target_compile_definitions(${target} PRIVATE CRANIO_EXECUTOR_NAME="${name}"
    CRANIO_EXECUTOR_STRATEGY=cranio::execution::Strategy::${strategy}
    CRANIO_EXECUTOR_DESCRIPTION="${description}")
endfunction()
cranio_executor(executor_projection projection kProjection
  "Algorithm 2 (Le et al.): breakthrough-triggered projection of T_aux along n, residual removal at v_safe")
cranio_executor(executor_stop stop kStop "Prior art: stop and retract at the first breakthrough")
cranio_executor(executor_open_loop open_loop kOpenLoop "T_main then T_aux with no perception (the paper's failing case)")
