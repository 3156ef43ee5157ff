//! ExternalLoads XML reader.

mod common;
use common::*;
use talus_io::*;

#[test]
fn walk1_grf_xml() {
    let Some(p) = shared_file("data/opensim/subject01_gait2354/subject01_walk1_grf.xml") else {
        return;
    };
    let x = read_external_loads(&p).unwrap();
    assert_eq!(x.name, "Ex2");
    assert_eq!(x.datafile.as_deref(), Some("subject01_walk1_grf.mot"));
    assert_eq!(x.external_loads_model_kinematics_file, None);
    assert_eq!(x.lowpass_cutoff_frequency_for_load_kinematics, None);
    assert_eq!(x.forces.len(), 2);
    let r = &x.forces[0];
    assert_eq!(r.name, "right");
    assert!(!r.is_disabled);
    assert_eq!(r.applied_to_body, "calcn_r");
    assert_eq!(r.force_expressed_in_body, "ground");
    assert_eq!(r.point_expressed_in_body, "ground");
    assert_eq!(r.force_identifier.as_deref(), Some("ground_force_v"));
    assert_eq!(r.point_identifier.as_deref(), Some("ground_force_p"));
    assert_eq!(r.torque_identifier.as_deref(), Some("ground_torque_"));
    assert_eq!(r.data_source_name.as_deref(), Some("Unassigned"));
    let l = &x.forces[1];
    assert_eq!(l.applied_to_body, "calcn_l");
    assert_eq!(l.force_identifier.as_deref(), Some("1_ground_force_v"));
    // The data file named in the XML exists beside it (paths are relative to the XML).
    let data = p.parent().unwrap().join(x.datafile.unwrap());
    let t = read_sto(data).unwrap();
    for f in &x.forces {
        let id = f.force_identifier.as_deref().unwrap();
        assert!(t.col_index(&format!("{id}x")).is_some(), "{id}x in grf.mot");
    }
}

#[test]
fn optional_fields_and_errors() {
    let xml = r#"<OpenSimDocument Version="40000"><ExternalLoads name="e">
<objects><ExternalForce name="f"><applied_to_body>calcn_r</applied_to_body>
<force_identifier>F</force_identifier><point_identifier></point_identifier></ExternalForce></objects>
<datafile>../grf.mot</datafile>
<external_loads_model_kinematics_file>ik.mot</external_loads_model_kinematics_file>
<lowpass_cutoff_frequency_for_load_kinematics>6</lowpass_cutoff_frequency_for_load_kinematics>
</ExternalLoads></OpenSimDocument>"#;
    let x = parse_external_loads(xml, "e.xml").unwrap();
    assert_eq!(x.datafile.as_deref(), Some("../grf.mot"));
    assert_eq!(
        x.external_loads_model_kinematics_file.as_deref(),
        Some("ik.mot")
    );
    assert_eq!(x.lowpass_cutoff_frequency_for_load_kinematics, Some(6.0));
    assert_eq!(x.forces[0].point_identifier, None);
    assert_eq!(x.forces[0].force_expressed_in_body, "ground");

    let bad = xml.replace(">6<", ">six<");
    let e = parse_external_loads(&bad, "e.xml").unwrap_err();
    assert_eq!(e.line(), Some(6), "{e}");
    assert!(e.to_string().starts_with("e.xml:6:"), "{e}");

    let e =
        parse_external_loads("<ExternalLoads>\n<objects>\n</ExternalLoads>", "m.xml").unwrap_err();
    assert_eq!(e.line(), Some(3), "{e}");
    let e = parse_external_loads(
        &xml.replace("<applied_to_body>calcn_r</applied_to_body>", ""),
        "n.xml",
    )
    .unwrap_err();
    assert!(e.to_string().contains("applied_to_body"), "{e}");
    assert_eq!(e.line(), Some(2));
}
