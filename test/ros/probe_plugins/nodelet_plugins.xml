<library path="lib/libtd_vio_test_nodelets">
  <class name="td_vio/test/FeatureFrameProbe" type="td_vio::test::FeatureFrameProbe" base_class_type="nodelet::Nodelet">
    <description>Test only: reports the address of each FeatureFrame it receives.</description>
  </class>
  <class name="td_vio/test/InitialStateProbe" type="td_vio::test::InitialStateProbe" base_class_type="nodelet::Nodelet">
    <description>Test only: reports the address of each InitialStateMsg it receives.</description>
  </class>
</library>
